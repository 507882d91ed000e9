// offnet bench: speed of the network on a device (a benchmark, never a test). Rounds after a
// warm-up; per-stage GPU timestamps; optional PyTorch eager CPU baseline run in the same process
// tree right after ours, with the ratio printed.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "app_common.hpp"
#include "frames.hpp"
#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/kernel_benchmarks.hpp"
#include "offnet/network.hpp"
#include "offnet/sensor_io.hpp"
#include "report_json.hpp"

namespace offnet::cli {
namespace {

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// Runs scripts/bench/bench_torch.py and returns its median ms (negative on failure).
std::string bench_round_label(int r, int rounds) {
    return "bench: round " + std::to_string(r + 1) + "/" + std::to_string(rounds);
}

std::string fmt_ms(double ms) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f ms", ms);
    return b;
}

double torch_baseline_ms(const std::string& weights, int w, int h, int rounds) {
    std::string cmd = "/usr/bin/python3 " + repo_dir() + "/scripts/bench/bench_torch.py --weights '" + weights +
                      "' --width " + std::to_string(w) + " --height " + std::to_string(h) + " --rounds " +
                      std::to_string(rounds) + " --threads 2";
    std::FILE* p = popen(cmd.c_str(), "r");
    if (!p) return -1;
    char buf[512];
    double ms = -1;
    while (std::fgets(buf, sizeof buf, p)) {
        std::string line = buf;
        auto k = line.find("median_ms=");
        if (k != std::string::npos) ms = std::atof(line.c_str() + k + 10);
    }
    return pclose(p) == 0 ? ms : -1;
}

// OFF-Net: "block2.3.attn.q" -> "stage2 attn.q"; "patch_embed3.proj" -> "stage3 patch_embed.proj".
// SNE-RoadSeg: "encoder_rgb_layer3.12.conv2" -> "rgb layer3 conv2" (the blocks of a stage summed);
// decoder convs ("conv2_2.conv1", "up3_1.conv1") stay one row each: they are 77% of the work.
std::string profile_key(const std::string& label) {
    for (const char* enc : {"encoder_rgb_", "encoder_another_"}) {
        const std::string e = enc;
        if (label.rfind(e, 0) != 0) continue;
        const std::string stream = e == "encoder_rgb_" ? "rgb " : "another ";
        const std::string rest = label.substr(e.size());
        const auto d1 = rest.find('.'), d2 = d1 == std::string::npos ? d1 : rest.find('.', d1 + 1);
        if (d2 == std::string::npos) return stream + rest;  // the stem conv
        return stream + rest.substr(0, d1) + " " + rest.substr(d2 + 1);
    }
    if (label.rfind("block", 0) == 0 && label.size() > 7) {
        auto dot2 = label.find('.', label.find('.') + 1);
        return "stage" + label.substr(5, 1) + " " + label.substr(dot2 + 1);
    }
    if (label.rfind("patch_embed", 0) == 0) return "stage" + label.substr(11, 1) + " patch_embed" + label.substr(12);
    return label;
}

// The sensor pipeline on the device for one bundled 1280x720 ORFD frame (image, calib, dense
// depth), median wall ms of `rounds` runs after a warm-up, from (a) its dense depth and (b) a
// LiDAR scan made from that depth: kSensorBenchPoints random pixels with depth back-projected
// through the calibration into the LiDAR frame, so projection, the host Delaunay triangulation
// and the rasterisation run on real geometry. 20k points: about what a 40-beam, 0.2-degree
// scan (72k points, ORFD's Pandar40P) puts in the camera's view.
// (A regular pixel lattice would be Qhull's worst case, thousands of cocircular points: 64k
// lattice points took ~1 s to triangulate, real scans are not lattices.)
constexpr int kSensorBenchPoints = 20000;
struct SensorTimes {
    double dense_ms = -1, lidar_ms = -1;
    size_t points = 0;
};
// A fixed sample of `count` LiDAR points that project onto the dense depth's pixels: each pixel
// back-projected through the projection. M [x y z 1]^T = s (u + 1, v + 1, 1)^T (pixel =
// round(su/s) - 1), inverted by the 3x3 part's cofactors (it is K R: well conditioned).
PointCloud points_behind_depth(const Tensor& depth, const FrameConfig& cfg, int count) {
    const float* M = cfg.projection.M;
    double a[3][3], t[3];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) a[r][c] = M[r * 4 + c];
        t[r] = M[r * 4 + 3];
    }
    double inv[3][3];
    const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                       a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                       a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
            const int r1 = (c + 1) % 3, r2 = (c + 2) % 3, c1 = (r + 1) % 3, c2 = (r + 2) % 3;
            inv[r][c] = (a[r1][c1] * a[r2][c2] - a[r1][c2] * a[r2][c1]) / det;
        }
    PointCloud cloud;
    uint32_t state = 12345u;
    auto uniform01 = [&state] {  // LCG: a fixed, platform-independent sample
        state = state * 1664525u + 1013904223u;
        return (state >> 8) * (1.0 / 16777216.0);
    };
    for (int tries = 0; tries < 40 * count && int(cloud.size()) < count; ++tries) {
        const double uf = uniform01() * (cfg.width - 1), vf = uniform01() * (cfg.height - 1);
        const double s = depth.data[int64_t(vf) * cfg.width + int64_t(uf)];
        if (!(s > 0)) continue;
        const double rhs[3] = {s * (uf + 1) - t[0], s * (vf + 1) - t[1], s - t[2]};
        for (int k = 0; k < 3; ++k)
            cloud.xyz.push_back(static_cast<float>(inv[k][0] * rhs[0] + inv[k][1] * rhs[1] + inv[k][2] * rhs[2]));
    }
    return cloud;
}

// Median wall time of `rounds` runs of `pipeline` on `in` after a warm-up (recording, JIT); with
// print_stages, each stage's median too, under the heading `what`.
double median_pipeline_ms(FramePipeline& pipeline, const FrameInputs& in, int rounds, bool print_stages,
                          const char* what) {
    pipeline.run(in, false);
    std::vector<double> ms;
    std::vector<std::string> order;
    std::map<std::string, std::vector<double>> stages;
    for (int r = 0; r < rounds; ++r) {
        auto t0 = std::chrono::steady_clock::now();
        const FrameResults res = pipeline.run(in, false);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        for (const StageTime& st : res.stage_times) {
            if (!stages.count(st.stage)) order.push_back(st.stage);
            stages[st.stage].push_back(st.ms);
        }
    }
    if (print_stages) {
        std::printf("  %s, median per stage (device timestamps; host wall time for the triangulation):\n", what);
        for (const std::string& st : order) std::printf("    %-22s %8.1f ms\n", st.c_str(), median(stages[st]));
    }
    return median(ms);
}

SensorTimes sensor_pipeline_ms(Engine& engine, int net_w, int net_h, int rounds, bool print_stages) {
    const std::string dir = repo_dir() + "/data/orfd-examples/y0613_1242/";
    const std::string stamp = "1623721491895";
    const OrfdCalib calib = read_orfd_calib(dir + "calib/" + stamp + ".txt");
    const Tensor depth = read_depth_png(dir + "dense_depth/" + stamp + ".png", 256.0f);
    const ImageU8 rgb = read_rgb(dir + "image_data/" + stamp + ".png");
    FrameConfig cfg;
    cfg.width = rgb.width;
    cfg.height = rgb.height;
    cfg.intrinsics = calib.intrinsics();
    cfg.net_width = net_w;
    cfg.net_height = net_h;
    cfg.projection = orfd_projection(calib, cfg.width, cfg.height);
    const PointCloud cloud = points_behind_depth(depth, cfg, kSensorBenchPoints);
    SensorTimes out;
    out.points = cloud.size();
    FramePipeline pipeline(engine, cfg);
    FrameInputs dense_in;
    dense_in.dense_depth = &depth;
    dense_in.rgb = &rgb;
    out.dense_ms = median_pipeline_ms(pipeline, dense_in, rounds, print_stages, "from dense depth");
    FrameInputs lidar_in;
    lidar_in.lidar = &cloud;
    lidar_in.rgb = &rgb;
    out.lidar_ms = median_pipeline_ms(pipeline, lidar_in, rounds, print_stages,
                                      "from the LiDAR scan (the triangulation overlaps project and prepare_rgb)");
    return out;
}

// --sensor-only: the device's sensor pipeline alone, its stages printed as they are timed.
int run_bench_sensor_only(const Args& args, int w, int h, int rounds) {
    if (wants_cpu(args)) throw UsageError("--sensor-only times the device's sensor pipeline: not with --device cpu");
    if (args.has("fp16-storage")) throw UsageError("--sensor-only runs no network: --fp16-storage does not apply");
    Engine engine(device_options(args));
    describe_device(engine.device());
    // The header first: the per-stage tables print while the pipeline is timed.
    std::printf("offnet bench --sensor-only on %s, %d round(s) after a warm-up (1280x720 ORFD frame -> rgb/sn at "
                "%dx%d)\n",
                engine.device().name.c_str(), rounds, w, h);
    const SensorTimes t = sensor_pipeline_ms(engine, w, h, rounds, true);
    std::printf(
        "  total from dense depth:      %10.1f ms median\n  total from a %zu-point LiDAR scan: %.1f ms median\n",
        t.dense_ms, t.points, t.lidar_ms);
    if (args.has("json")) {
        Json report = report_base("offnet-bench-sensor/1");
        report["device"] = device_json(engine.device());
        report["rounds"] = rounds;
        report["width"] = w;
        report["height"] = h;
        report["units"] = {{"*_ms", "milliseconds, median of the rounds"}};
        report["sensor_dense_ms"] = t.dense_ms;
        report["sensor_lidar_ms"] = t.lidar_ms;
        report["sensor_points"] = t.points;
        write_json_report(args.get("json"), report);
    }
    return 0;
}

// What a network's bench measured: wall times of the rounds, and on a device the stage times, the
// dispatchers' FLOPs and bytes, the memory, the reference GEMM and the sensor pipeline.
struct NetworkTimes {
    std::vector<double> totals;
    std::map<std::string, double> flops;     // per profile row, every conv counted as the direct one
    std::map<std::string, double> executed;  // per profile row: what the kernels execute (Winograd: less)
    std::map<std::string, double> bytes;     // per profile row: minimum bytes moved
    double total_flops = 0, total_executed = 0;
    double gemm_gflops = 0, gemm_ms = 0;
    std::map<std::string, std::vector<double>> per_stage;
    std::string device;
    std::optional<DeviceInfo> device_info;
    uint64_t peak = 0;
    SensorTimes sensor;
};

// The two inputs, seeded: rgb and the model's second input.
struct BenchInputs {
    Tensor rgb, second;
};
BenchInputs bench_inputs(const ModelInfo& info, int w, int h) {
    return {random_tensor({1, 3, h, w}, 1, 0.0f, 1.0f), info.second_input == SecondInput::Normals
                                                            ? random_tensor({1, 3, h, w}, 2, -1.0f, 1.0f)
                                                            : random_tensor({1, 1, h, w}, 2, 0.0f, 0.3f)};
}

// Runs `run()` `rounds` times, each timed on the wall clock and noted, with `after()` (untimed)
// after each: the milliseconds of each round.
template <typename Run, typename After>
std::vector<double> time_rounds(int rounds, Run run, After after) {
    std::vector<double> ms;
    for (int r = 0; r < rounds; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        run();
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        note("%s: %s\n", bench_round_label(r, rounds).c_str(), fmt_ms(ms.back()).c_str());
        after();
    }
    return ms;
}

NetworkTimes time_on_cpu_reference(const Args& args, const StateDict& state, const BenchInputs& in, int rounds) {
    if (args.has("fp16-storage")) throw UsageError("--fp16-storage needs a Vulkan device, not --device cpu");
    NetworkTimes out;
    std::unique_ptr<Model> net = load_cpu_model(state);
    out.device = "cpu-reference";
    Phase warm_up("bench: warm-up run");
    net->forward(in.rgb, in.second);
    warm_up.done();
    out.totals = time_rounds(
        rounds, [&] { net->forward(in.rgb, in.second); }, [] {});
    return out;
}

NetworkTimes time_on_device(const Args& args, const StateDict& state, const ModelInfo& info, const BenchInputs& in,
                            int w, int h, int rounds) {
    NetworkTimes out;
    const bool profile = args.has("profile");
    Engine engine(device_options(args));
    describe_device(engine.device());
    out.device = engine.device().name;
    out.device_info = engine.device();
    GpuNetworkOptions net_options;
    net_options.profile = profile;
    net_options.fp16_storage = args.has("fp16-storage");
    Phase recording("bench: recording " + info.name + " at " + std::to_string(w) + "x" + std::to_string(h) + " on " +
                    out.device + " (builds its pipelines)");
    std::unique_ptr<DeviceModel> net = load_device_model(engine, state, w, h, net_options);
    recording.done();
    out.peak = net->device_bytes();
    // Warm-up: the driver's JIT compile of every pipeline, first touch of the memory.
    Phase warm_up("bench: warm-up run (the driver compiles each kernel on first use)");
    net->forward(in.rgb, in.second);
    warm_up.done();
    // Per profile row (or one "total" row), and summed.
    const auto add_rows = [&](const std::map<std::string, double>& per_label, std::map<std::string, double>& rows) {
        double sum = 0;
        for (auto& [label, v] : per_label) {
            rows[profile ? profile_key(label) : "total"] += v;
            sum += v;
        }
        return sum;
    };
    out.total_flops = add_rows(net->op_flops(), out.flops);
    out.total_executed = add_rows(net->op_executed_flops(), out.executed);
    add_rows(net->op_bytes(), out.bytes);
    // After each round, its per-stage (or, with --profile, per-op-kind per stage) sums.
    const auto stage_sums = [&] {
        std::map<std::string, double> round;
        for (auto& s : net->stage_times()) round[profile_key(s.stage)] += s.ms;
        for (auto& [k, v] : round) out.per_stage[k].push_back(v);
    };
    out.totals = time_rounds(
        rounds, [&] { net->forward(in.rgb, in.second); }, stage_sums);
    if (profile) {
        const KernelTiming gemm = reference_gemm(engine);
        out.gemm_gflops = gemm.gflops();
        out.gemm_ms = gemm.ms;
    }
    if (!args.has("no-sensor"))
        out.sensor = sensor_pipeline_ms(engine, w, h, rounds, std::getenv("OFFNET_BENCH_SENSOR_STAGES") != nullptr);
    return out;
}

// A profile row's FLOPs or bytes, 0 where the dispatchers reported none.
double row_value(const std::map<std::string, double>& rows, const std::string& row) {
    const auto it = rows.find(row);
    return it == rows.end() ? 0 : it->second;
}

// The per-stage table, with GFLOP/s and GB/s where the dispatchers reported them.
void print_stage_table(const Args& args, const NetworkTimes& t) {
    // GB/s is printed where the dispatchers report bytes (the --profile rows): only then is it named.
    bool any_bytes = false;
    for (const auto& [stage, v] : t.per_stage) any_bytes = any_bytes || row_value(t.bytes, stage) > 0;
    if (!t.per_stage.empty())
        std::printf("  GPU timestamps, median per %s%s\n", args.has("profile") ? "op kind and stage" : "stage",
                    any_bytes ? "; GB/s counts each tensor an op reads or writes once" : "");
    for (const auto& [stage, v] : t.per_stage) {
        const double ms = median(v), f = row_value(t.flops, stage), x = row_value(t.executed, stage);
        const double b = row_value(t.bytes, stage);
        std::printf("  %-30s %10.1f ms", stage.c_str(), ms);
        if (f > 0) std::printf("  %7.2f GFLOP/s", f / ms / 1e6);
        if (x > 0 && std::abs(x - f) > 1e-3 * f) std::printf(" (%.2f executed)", x / ms / 1e6);
        if (b > 0) std::printf("  %7.2f GB/s", b / ms / 1e6);
        std::printf("\n");
    }
}

// The network's share of the best GEMM on the same device, and SNE-RoadSeg's decoder's: its conv
// blocks (conv*_*) and upsample layers (up*_*, whose im2col interpolates), the bulk of its work.
void print_gemm_shares(const NetworkTimes& t, double med) {
    if (t.gemm_gflops <= 0) return;
    std::printf("  best GEMM, same device: %7.2f GFLOP/s (gemm_vec4, 2048x1024x1024, %.1f ms): the network "
                "reaches %.0f%% of it\n",
                t.gemm_gflops, t.gemm_ms, 100.0 * (t.total_flops / med / 1e6) / t.gemm_gflops);
    for (const char* prefix : {"conv", "up"}) {
        double dec_flops = 0, dec_ms = 0;
        for (const auto& [stage, v] : t.per_stage)
            if (stage.rfind(prefix, 0) == 0 && t.flops.count(stage)) {
                dec_flops += t.flops.at(stage);
                dec_ms += median(v);
            }
        if (dec_ms > 0)
            std::printf("  decoder %-12s %10.1f ms, %.1f GFLOP, %.2f GFLOP/s: %.0f%% of the best GEMM\n",
                        prefix[0] == 'c' ? "conv blocks:" : "upsampling:", dec_ms, dec_flops / 1e9,
                        dec_flops / dec_ms / 1e6, 100.0 * dec_flops / dec_ms / 1e6 / t.gemm_gflops);
    }
}

void print_network_times(const Args& args, const ModelInfo& info, const NetworkTimes& t, int w, int h, int rounds) {
    const double med = median(t.totals);
    std::printf("offnet bench: %s at %dx%d on %s, %d round(s) after a warm-up%s\n", info.name.c_str(), w, h,
                t.device.c_str(), rounds, args.has("fp16-storage") ? ", fp16 storage" : "");
    const std::string cpu = cpu_model(), features = cpu_features();
    std::printf("  CPU:                 %s\n", cpu.empty() ? "(unknown)" : cpu.c_str());
    if (!features.empty()) std::printf("  CPU features:        %s\n", features.c_str());
    const std::string width_note = t.device_info ? lavapipe_width_note(*t.device_info) : "";
    if (!width_note.empty()) std::printf("  note:                %s\n", width_note.c_str());
    std::printf("  parameters:          %lld\n", static_cast<long long>(info.parameters));
    if (t.peak) std::printf("  device memory:       %.1f MiB (weights + activations)\n", t.peak / 1048576.0);
    print_stage_table(args, t);
    std::printf("  total (wall):        %10.1f ms median, min %.1f, max %.1f\n", med,
                *std::min_element(t.totals.begin(), t.totals.end()),
                *std::max_element(t.totals.begin(), t.totals.end()));
    std::printf("  frames per second:   %10.3f\n", 1000.0 / med);
    if (t.sensor.dense_ms >= 0)
        std::printf("  sensor pipeline:     %10.1f ms from dense depth, %.1f ms from a %zu-point LiDAR scan "
                    "(1280x720 ORFD frame -> rgb/sn at %dx%d): %.1f%% and %.1f%% of the network's median\n",
                    t.sensor.dense_ms, t.sensor.lidar_ms, t.sensor.points, w, h, 100.0 * t.sensor.dense_ms / med,
                    100.0 * t.sensor.lidar_ms / med);
    if (t.total_flops > 0)
        std::printf("  network work:        %10.1f GFLOP per frame, %.2f GFLOP/s average\n", t.total_flops / 1e9,
                    t.total_flops / med / 1e6);
    // What the kernels run: channels padded to multiples of 4, Winograd's fewer multiplies. The
    // line above counts every conv as the direct one on its real channels: the effective rate.
    if (t.total_executed > 0 && std::abs(t.total_executed - t.total_flops) > 1e-3 * t.total_flops)
        std::printf("  executed work:       %10.1f GFLOP per frame, %.2f GFLOP/s average (as the kernels run "
                    "it: padded channels, Winograd convs; the line above is the direct convs' count)\n",
                    t.total_executed / 1e9, t.total_executed / med / 1e6);
    print_gemm_shares(t, med);
}

// --compare-torch: PyTorch's eager CPU median on the same weights (a random checkpoint is saved for
// it), printed beside the engine's; -1 when not asked or when PyTorch failed.
double torch_comparison(const Args& args, const StateDict& state, const ModelInfo& info, int w, int h, int torch_rounds,
                        double med) {
    if (!args.has("compare-torch")) return -1;
    std::string weights = args.get("weights");
    if (weights.empty()) {
        weights = "/tmp/offnet_bench_random_" + info.architecture + ".safetensors";
        save_safetensors(weights, state);
    }
    const double torch_ms = torch_baseline_ms(weights, w, h, torch_rounds);
    if (torch_ms > 0)
        std::printf(
            "  PyTorch eager CPU:   %10.1f ms median (same weights, 2 threads)\n  ratio torch/offnet:  %10.2fx\n",
            torch_ms, torch_ms / med);
    else
        std::printf("  PyTorch baseline failed (is /usr/bin/python3 with torch installed?)\n");
    return torch_ms;
}

Json bench_json(const Args& args, const ModelInfo& info, const NetworkTimes& t, int w, int h, int rounds,
                double torch_ms) {
    const double med = median(t.totals);
    const auto ms_or_null = [](double v) { return v >= 0 ? Json(v) : Json(nullptr); };
    Json report = report_base("offnet-bench/1");
    report["model"] = info.architecture;
    report["variant"] = info.short_name;
    report["weights"] = args.has("weights") ? Json(args.get("weights")) : Json(nullptr);
    report["weights_sha256"] = args.has("weights") ? Json(sha256_file(args.get("weights"))) : Json(nullptr);
    report["seed"] = args.has("weights") ? Json(nullptr) : Json(args.get_int("seed", 0));
    report["width"] = w;
    report["height"] = h;
    report["device"] = t.device;
    report["device_info"] = t.device_info ? device_json(*t.device_info) : Json(nullptr);
    report["rounds"] = rounds;
    report["fp16_storage"] = args.has("fp16-storage");
    report["units"] = {{"*_ms", "milliseconds (median of the rounds; stages: GPU timestamps)"},
                       {"peak_device_bytes", "bytes"},
                       {"gflop_per_frame", "1e9 FLOP, 2 per multiply-add, every conv counted as the direct one"},
                       {"gflop_executed_per_frame", "1e9 FLOP the kernels execute (Winograd convs: fewer)"}};
    report["median_ms"] = med;
    report["fps"] = 1000.0 / med;
    // null: not measured (--no-sensor, --device cpu), not a time.
    report["sensor_dense_ms"] = ms_or_null(t.sensor.dense_ms);
    report["sensor_lidar_ms"] = ms_or_null(t.sensor.lidar_ms);
    report["params"] = info.parameters;
    report["gflop_per_frame"] = t.total_flops / 1e9;
    report["gflop_executed_per_frame"] = t.total_executed / 1e9;
    report["peak_device_bytes"] = t.peak ? Json(t.peak) : Json(nullptr);
    Json stages = Json::object();
    for (const auto& [stage, v] : t.per_stage) stages[stage] = median(v);
    report["stages_ms"] = stages;
    report["torch_median_ms"] = ms_or_null(torch_ms);
    report["ratio_torch_over_offnet"] = torch_ms > 0 ? Json(torch_ms / med) : Json(nullptr);
    return report;
}

}  // namespace

int run_bench(const Args& args) {
    if (args.has("ops")) return run_bench_ops(args);
    int w = 1280, h = 704;
    args.get_size("size", w, h);
    const int rounds = args.get_int("rounds", 3, 1, 100000);
    const int torch_rounds = args.get_int("torch-rounds", 2, 1, 100000);  // checked before any work
    if (args.has("sensor-only")) return run_bench_sensor_only(args, w, h, rounds);
    const StateDict state = load_weights(args, true, [&](const ModelInfo& m) { check_size_flag(m, w, h); });
    const ModelInfo info = identify_model(state);
    const BenchInputs in = bench_inputs(info, w, h);
    const NetworkTimes t = wants_cpu(args) ? time_on_cpu_reference(args, state, in, rounds)
                                           : time_on_device(args, state, info, in, w, h, rounds);
    print_network_times(args, info, t, w, h, rounds);
    const double torch_ms = torch_comparison(args, state, info, w, h, torch_rounds, median(t.totals));
    if (args.has("json")) write_json_report(args.get("json"), bench_json(args, info, t, w, h, rounds, torch_ms));
    return 0;
}

}  // namespace offnet::cli
