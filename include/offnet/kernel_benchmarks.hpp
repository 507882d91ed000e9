// Kernel benchmarks (`offnet bench --ops`, and the reference GEMM of `bench --profile`): each of
// OFF-Net b2's hot kernels alone, at the shapes the network gives them at 1280x704 (stage 1
// unless named), GPU-timed. A benchmark, never a test.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/model.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct KernelTiming {
    std::string name;
    double ms = 0;     // best GPU time of the replays after a warm-up
    double flops = 0;  // 2 per multiply-add
    double bytes = 0;  // tensors read once + written once: the kernel's minimum memory traffic
    double gflops() const { return flops / ms / 1e6; }
    double gbytes_per_s() const { return bytes / ms / 1e6; }
};

// Runs the benchmarks whose name contains `only` ("" = all the network's kernels; the tuning
// probes, named "probe ...", only when `only` contains "probe"): one warm-up each, then `rounds`
// rounds that replay every selected kernel once, in turn; each kernel's figure is its best round.
// `on_result` is called for each kernel once all rounds are done. An `only` that matches no
// kernel is an InvalidArgument listing them.
std::vector<KernelTiming> run_kernel_benchmarks(Engine& engine, int rounds, const std::string& only = "",
                                                const std::function<void(const KernelTiming&)>& on_result = {});

// The engine's own GEMM on 2048x1024x1024 (best of 3 after a warm-up): the reference figure
// that a network's average GFLOP/s is compared with.
KernelTiming reference_gemm(Engine& engine);

}  // namespace offnet
OFFNET_PUBLIC_END
