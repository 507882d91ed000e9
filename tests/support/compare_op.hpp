// compare_op: runs one op on the CPU reference and on the GPU with the same random inputs and
// compares them (max abs, max rel, NMSE) against the op's stated tolerance. Used over a grid of
// shapes that includes 1, primes and non-multiples of every tile size.
#pragma once
#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

#include "support/compare.hpp"

namespace offnet::test {

using Inputs = std::vector<Tensor>;
using CpuOp = std::function<Tensor(const Inputs&)>;
using GpuOp = std::function<Tensor(gpu::Gpu&, const std::vector<gpu::GpuTensor>&)>;

inline Comparison compare_op(const std::string& what, const Inputs& inputs, const CpuOp& cpu, const GpuOp& gpu_op,
                             const Tolerance& tol) {
    gpu::Gpu& g = test_gpu();
    std::vector<gpu::GpuTensor> dev;
    for (size_t i = 0; i < inputs.size(); ++i) dev.push_back(gpu::upload(g, inputs[i], what + ".in" + std::to_string(i)));
    Tensor want = cpu(inputs);
    Tensor got = gpu_op(g, dev);
    Comparison c = compare(got, want, tol);
    EXPECT_TRUE(c.passed(tol)) << what << ": " << c.summary();
    return c;
}

// A seed and a readable case name from a case's dimensions (op tests over grids of shapes).
inline uint32_t seed_of(std::initializer_list<int64_t> dims) {
    uint32_t s = 17;
    for (auto d : dims) s = s * 31 + static_cast<uint32_t>(d);
    return s;
}
inline std::string name_of(const char* op, std::initializer_list<int64_t> dims) {
    std::string s = op;
    for (auto d : dims) s += "_" + std::to_string(d);
    return s;
}

// Runs `record` on the test GPU and downloads `out`.
template <class F>
Tensor run_gpu(gpu::Gpu& g, const gpu::GpuTensor& out, F&& record) {
    gpu::run_now(g, record);
    return gpu::download(out);
}

}  // namespace offnet::test
