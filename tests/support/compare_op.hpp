// compare_op: runs one op on the CPU reference and on the GPU with the same random inputs and
// compares them (max abs, max rel, NMSE) against the op's stated tolerance. Used over a grid of
// shapes that includes 1, primes and non-multiples of every tile size.
#pragma once
#include <gtest/gtest.h>

#include <functional>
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

// Runs `record` on the test GPU and downloads `out`.
template <class F>
Tensor run_gpu(gpu::Gpu& g, const gpu::GpuTensor& out, F&& record) {
    gpu::run_now(g, record);
    return gpu::download(out);
}

}  // namespace offnet::test
