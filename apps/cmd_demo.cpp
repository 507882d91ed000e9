// offnet demo: the whole pipeline on the bundled real ORFD frames (data/orfd-examples), with
// per-stage times and the GPU-vs-CPU agreement of the pipeline on the first frame.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "app_common.hpp"
#include "frames.hpp"
#include "offnet/error.hpp"
#include "offnet/evaluation.hpp"
#include "offnet/model.hpp"
#include "offnet/validation.hpp"

namespace offnet::cli {

int run_demo(const Args& args) {
    RunnerOptions opt = runner_options(args, true);
    const std::string data = args.get("data", repo_dir() + "/data/orfd-examples/y0613_1242");
    const std::string out_dir = args.get("out", "demo_out");
    std::vector<OrfdFrame> frames = list_orfd_frames(data, "", kOrfdInferParts);
    require_complete(frames);
    StateDict weights;
    std::string model_name = "geometric baseline (no --weights)";
    if (!opt.geometric) {
        weights = load_weights(args, args.has("variant"), [&](const ModelInfo& m) {
            if (args.has("size")) check_size_flag(m, opt.net_width, opt.net_height);
        });
        const ModelInfo info = identify_model(weights);
        model_name = info.name;
        const bool no_sparse = std::none_of(frames.begin(), frames.end(),
                                            [](const OrfdFrame& f) { return std::filesystem::exists(f.sparse_depth); });
        if (info.sparse_depth_by_default && opt.depth_input == DepthInput::Auto && no_sparse) {
            // The bundled frames have dense depth only (no scan, no sparse_depth/).
            std::printf("note: these frames carry no LiDAR scan or sparse depth: %s gets their dense depth "
                        "(--depth-input dense)\n",
                        info.name.c_str());
            opt.depth_input = DepthInput::Dense;
        }
    }
    Engine engine(device_options(args));
    describe_device(engine.device());
    std::printf("offnet demo: %zu ORFD frame(s) from %s on %s, model: %s\n", frames.size(), data.c_str(),
                engine.device().name.c_str(), model_name.c_str());
    std::map<std::string, double> stage_ms;
    std::vector<FrameJob> jobs;
    jobs.reserve(frames.size());
    for (const auto& f : frames)
        jobs.push_back({FrameFiles{f.timestamp, f.image, f.dense_depth, "", f.calib, "",
                                   std::filesystem::exists(f.sparse_depth) ? f.sparse_depth : ""},
                        "",
                        {}});
    choose_network_size(args, opt, jobs, opt.geometric ? 32 : identify_model(weights).size_multiple);
    Phase recording(runner_phase(opt, opt.geometric ? nullptr : &weights, &engine));
    FreespaceRunner runner(&engine, opt.geometric ? nullptr : &weights, opt);
    recording.done();
    Progress progress(frames.size(), "demo");
    // Pipelined like infer and eval: frame t+1's sensor pipeline runs while the network runs frame t.
    double first_frame_s = 0;
    size_t done = 0;
    for_each_frame(
        runner, jobs,
        [&](const FrameJob& j, FrameOutput& out) {
            write_frame_outputs(out_dir, j.files.name, out, false);
            for (const auto& t : out.times) stage_ms[t.stage] += t.ms;
            // The share of the mask written (at the image's size), not of the network's output:
            // nearest-neighbour upsampling moves it by a few tenths of a percent.
            const auto& p = out.prediction;
            const ImageU8 mask = class_mask_picture(p.class_map, p.w4, p.h4, out.rgb.width, out.rgb.height);
            const size_t free_px = static_cast<size_t>(std::count(mask.data.begin(), mask.data.end(), uint8_t(255)));
            if (!isatty(1))
                std::printf("  %s: %.1f%% freespace\n", j.files.name.c_str(),
                            100.0 * free_px / std::max<size_t>(mask.data.size(), 1));
            if (done++ == 0) first_frame_s = progress.elapsed_s();
            progress.step(j.files.name);
        },
        [&](const FrameJob& j, const std::string& why) { throw Error("frame " + j.files.name + ": " + why); });
    progress.finish();
    const double total_s = progress.elapsed_s();
    std::printf("first frame %.2f frames/s; sequence of %zu: %.2f frames/s (%.2f after the first)\n",
                1.0 / first_frame_s, frames.size(), frames.size() / total_s,
                rate_after_first(frames.size(), total_s, first_frame_s));
    std::printf("per-stage time, mean per frame:\n");
    for (const auto& [stage, ms] : stage_ms) std::printf("  %-24s %8.1f ms\n", stage.c_str(), ms / frames.size());

    // GPU vs CPU reference on the first frame's sensor pipeline (the rows of offnet validate).
    const OrfdFrame& f = frames.front();
    std::printf("device vs CPU reference, sensor pipeline of frame %s:\n", f.timestamp.c_str());
    for (const auto& r : validate_frame(engine, f.image, f.dense_depth, f.calib, opt.net_width, opt.net_height))
        std::printf("  %-16s max abs %.2e  NMSE %.2e  %s\n", r.name.c_str(), r.max_abs, r.nmse,
                    r.passed ? "ok" : "FAIL");
    std::printf("pictures written to %s/ (<ts>_overlay.png: RGB | normals | freespace in green)\n", out_dir.c_str());
    return 0;
}

}  // namespace offnet::cli
