// The tests' view of the checking module: compare a GPU (or candidate) tensor with a reference
// tensor (max abs error, max rel error, NMSE against a stated tolerance), and the test device.
#pragma once
#include <string>
#include "support/golden_skip.hpp"

#include "core/tensor_check.hpp"
#include "core/tolerances.hpp"
#include "host/gpu_tensor.hpp"
#include "offnet/tensor.hpp"

namespace offnet {
class Engine;
}

namespace offnet::test {

// One comparison for every check (core/tensor_check.hpp: abs-or-rel per element, NMSE,
// the NaN rule, a real shape check); named tolerances in core/tolerances.hpp.
using check::compare;
using check::Comparison;
using check::Tolerance;

// The process-wide device used by tests (lavapipe in CI; OFFNET_TEST_DEVICE selects another),
// validation layers on.
gpu::Gpu& test_gpu();
Engine& test_engine();

}  // namespace offnet::test

// gtest assertion: EXPECT_CLOSE(got, want, tol) fails with the figures, the tolerance and its
// reason when the comparison does not pass (and prints nothing when it does).
#define EXPECT_CLOSE(got, want, tol)                                                                                 \
    do {                                                                                                             \
        const ::offnet::check::Tolerance& offnet_tol_ = (tol);                                                       \
        auto offnet_cmp_ = ::offnet::check::compare((got), (want), offnet_tol_);                                     \
        EXPECT_TRUE(offnet_cmp_.passed(offnet_tol_))                                                                 \
            << offnet_cmp_.summary() << " (tolerance " << offnet_tol_.name << ": abs " << offnet_tol_.abs << " rel " \
            << offnet_tol_.rel << " nmse " << offnet_tol_.nmse << "; " << offnet_tol_.reason << ")";                 \
    } while (0)
