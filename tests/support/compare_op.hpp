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

#include "core/half_float.hpp"
#include "host/vk/command_sequence.hpp"
#include "support/compare.hpp"

namespace offnet::test {

using Inputs = std::vector<Tensor>;
using CpuOp = std::function<Tensor(const Inputs&)>;
using GpuOp = std::function<Tensor(gpu::Gpu&, const std::vector<gpu::GpuTensor>&)>;

inline Comparison compare_op(const std::string& what, const Inputs& inputs, const CpuOp& cpu, const GpuOp& gpu_op,
                             const Tolerance& tol) {
    gpu::Gpu& g = test_gpu();
    std::vector<gpu::GpuTensor> dev;
    for (size_t i = 0; i < inputs.size(); ++i)
        dev.push_back(gpu::upload(g, inputs[i], what + ".in" + std::to_string(i)));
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

// One op checked in every storage kind it runs in, the way ncnn's layer test loops over its
// options: the harness uploads the inputs in the kind under test, the op records into `seq` and
// returns its output, made with output(). F32: raw inputs, the op's fp32 tolerance. F16: the
// inputs rounded to binary16 on both sides (so they upload exactly), the output stored as binary16
// (checked: 2 bytes a value) and held to tolerances::kFp16Op.
struct OpRun {
    gpu::Gpu& g;
    gpu::Storage storage;
    vk::CommandSequence& seq;
    std::vector<gpu::GpuTensor> keep;  // alive until the sequence has run
    gpu::GpuTensor input(const Tensor& t, const std::string& name) {
        keep.push_back(gpu::upload(g, t, name, storage));
        return keep.back();
    }
    gpu::GpuTensor output(std::vector<int64_t> shape, const std::string& name) {
        keep.push_back(gpu::empty(g, std::move(shape), name, storage));
        return keep.back();
    }
};
using StorageOp = std::function<gpu::GpuTensor(OpRun&, const Inputs&)>;

inline const char* storage_name(gpu::Storage s) { return s == gpu::Storage::F16 ? "fp16" : "fp32"; }

inline void check_op_storages(const std::string& what, const Inputs& raw, const CpuOp& cpu, const StorageOp& op,
                              const Tolerance& fp32_tol,
                              std::initializer_list<gpu::Storage> storages = {gpu::Storage::F32, gpu::Storage::F16}) {
    gpu::Gpu& g = test_gpu();
    for (gpu::Storage storage : storages) {
        SCOPED_TRACE(what + " [" + storage_name(storage) + " storage]");
        const bool f16 = storage == gpu::Storage::F16;
        Inputs inputs;
        for (const Tensor& t : raw) inputs.push_back(f16 ? gpu::round_to_half(t) : t);
        const Tolerance& tol = f16 ? tolerances::kFp16Op : fp32_tol;
        const Tensor want = cpu(inputs);
        vk::CommandSequence seq(g.ctx, g.pipelines);
        OpRun run{g, storage, seq, {}};
        seq.begin();
        const gpu::GpuTensor out = op(run, inputs);
        seq.end();
        seq.submit_and_wait();
        ASSERT_EQ(out.half(), f16) << "the op's output is not stored in the storage under test";
        if (f16) {
            EXPECT_EQ(out.buffer->size(), VkDeviceSize(out.numel()) * 2) << "fp16 tensors take 2 bytes per value";
        }
        EXPECT_CLOSE(gpu::download(out), want, tol);
    }
}

// Runs `record` on the test GPU and downloads `out`.
template <class F>
Tensor run_gpu(gpu::Gpu& g, const gpu::GpuTensor& out, F&& record) {
    gpu::run_now(g, record);
    return gpu::download(out);
}

}  // namespace offnet::test
