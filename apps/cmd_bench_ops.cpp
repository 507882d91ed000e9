// offnet bench --ops: each of the network's hot kernels alone, at the shapes OFF-Net b2 gives
// them at 1280x704 (stage 1 unless named), GPU-timed: the quickest way to see whether a shader
// change pays before running the whole network. A benchmark, never a test. The kernels live in
// the library (offnet/kernel_benchmarks.hpp); this prints them.
#include <cstdio>

#include "app_common.hpp"
#include "offnet/kernel_benchmarks.hpp"
#include "offnet/network.hpp"
#include "report_json.hpp"

namespace offnet::cli {

int run_bench_ops(const Args& args) {
    Engine engine(device_options(args));
    describe_device(engine.device());
    const int rounds = args.get_int("rounds", 3, 1, 100000);
    std::printf("offnet bench --ops on %s (best of %d rounds after a warm-up, each round every kernel in turn; "
                "stage-1 shapes of b2 at 1280x704)\n",
                engine.device().name.c_str(), rounds);
    const std::string cpu = cpu_model(), features = cpu_features();
    std::printf("  CPU: %s%s%s\n", cpu.empty() ? "(unknown)" : cpu.c_str(), features.empty() ? "" : "; ",
                features.c_str());
    if (const std::string note = lavapipe_width_note(engine.device()); !note.empty())
        std::printf("  note: %s\n", note.c_str());
    Json kernels = Json::array();
    run_kernel_benchmarks(engine, rounds, args.get("op"), [&](const KernelTiming& t) {
        // Names up to 48 columns keep the figures aligned; a longer one takes its own line.
        if (t.name.size() > 48)
            std::printf("  %s\n  %-48s", t.name.c_str(), "");
        else
            std::printf("  %-48s", t.name.c_str());
        std::printf(" %9.2f ms %8.2f GFLOP/s %8.2f GB/s\n", t.ms, t.gflops(), t.gbytes_per_s());
        std::fflush(stdout);
        kernels.push_back(
            {{"name", t.name}, {"ms", t.ms}, {"gflop_per_s", t.gflops()}, {"gb_per_s", t.gbytes_per_s()}});
    });
    if (args.has("json")) {
        Json report = report_base("offnet-bench-ops/1");
        report["device"] = device_json(engine.device());
        report["rounds"] = rounds;
        report["units"] = {{"ms", "best GPU time of the rounds"},
                           {"gflop_per_s", "1e9 FLOP/s, 2 per multiply-add"},
                           {"gb_per_s", "1e9 bytes/s, each tensor read or written once"}};
        report["kernels"] = kernels;
        write_json_report(args.get("json"), report);
    }
    return 0;
}

}  // namespace offnet::cli
