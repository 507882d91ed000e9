// offnet bench --ops: each of the network's hot kernels alone, at the shapes OFF-Net b2 gives
// them at 1280x704 (stage 1 unless named), GPU-timed: the quickest way to see whether a shader
// change pays before running the whole network. A benchmark, never a test. The kernels live in
// the library (offnet/kernel_benchmarks.hpp); this prints them.
#include <cstdio>

#include "app_common.hpp"
#include "offnet/kernel_benchmarks.hpp"
#include "offnet/network.hpp"

namespace offnet::cli {

int run_bench_ops(const Args& args) {
    Engine engine(device_options(args));
    const int rounds = args.get_int("rounds", 3, 1, 100000);
    std::printf("offnet bench --ops on %s (best of %d after a warm-up; stage-1 shapes of b2 at 1280x704)\n",
                engine.device().name.c_str(), rounds);
    run_kernel_benchmarks(engine, rounds, args.get("op"), [](const KernelTiming& t) {
        std::printf("  %-34s %9.2f ms %8.2f GFLOP/s %8.2f GB/s\n", t.name.c_str(), t.ms, t.gflops(), t.gbytes_per_s());
        std::fflush(stdout);
    });
    return 0;
}

}  // namespace offnet::cli
