// The op comparison harness: compares a GPU (or candidate) tensor with a reference tensor and
// reports max abs error, max rel error and NMSE against stated tolerances.
#pragma once
#include <string>

#include "host/gpu_tensor.hpp"
#include "offnet/tensor.hpp"

namespace offnet {
class Engine;
}

namespace offnet::test {

struct Tolerance {
    double abs = 1e-5;   // |a - b| <= abs + rel * |b| must hold for every element ("abs-or-rel")
    double rel = 1e-4;
    double nmse = 1e-9;  // sum (a-b)^2 / sum b^2
};

struct Comparison {
    double max_abs = 0, max_rel = 0, nmse = 0;
    int64_t worst_index = -1, violations = 0, count = 0;
    bool shape_ok = true;
    bool passed(const Tolerance& t) const { return shape_ok && violations == 0 && nmse <= t.nmse; }
    std::string summary() const;
};

Comparison compare(const Tensor& got, const Tensor& want, const Tolerance& tol);

// The process-wide device used by tests (lavapipe in CI; OFFNET_TEST_DEVICE selects another),
// validation layers on.
gpu::Gpu& test_gpu();
Engine& test_engine();

}  // namespace offnet::test

// gtest assertion: EXPECT_CLOSE(got, want, tol) prints the figures on failure and on success.
#define EXPECT_CLOSE(got, want, tol)                                                                \
    do {                                                                                            \
        auto offnet_cmp_ = ::offnet::test::compare((got), (want), (tol));                           \
        EXPECT_TRUE(offnet_cmp_.passed(tol)) << offnet_cmp_.summary();                              \
    } while (0)
