// offnet infer: freespace masks, probability and overlay pictures for one frame, a sequence or
// an ORFD split.
#include <cstdio>

#include "app_common.hpp"
#include "frames.hpp"
#include "offnet/error.hpp"

namespace offnet::cli {

int run_infer(const Args& args) {
    RunnerOptions opt = runner_options(args);
    std::vector<FrameJob> jobs = collect_frames(args, false);
    const std::unique_ptr<FrameRunner> frames =
        open_frame_runner(args, opt, jobs, [&] { prepare_output_dir(args.get("out"), "--out"); });
    FreespaceRunner& runner = *frames->runner;
    const std::string out_dir = args.get("out");
    Progress progress(jobs.size(), "infer");
    size_t done = 0, skipped = 0;
    double first_frame_ms = 0;
    for_each_frame(
        runner, jobs,
        [&](const FrameJob& j, FrameOutput& out) {
            write_frame_outputs(j.sequence.empty() ? out_dir : out_dir + "/" + j.sequence, j.files.name, out,
                                args.has("logits"));
            if (done++ == 0) first_frame_ms = progress.elapsed_s() * 1000;
            progress.step(j.files.name);
        },
        [&](const FrameJob& j, const std::string& why) {
            std::fprintf(stderr, "skipping frame %s: %s\n", j.files.name.c_str(), why.c_str());
            ++skipped;
            progress.skipped(j.files.name);
        });
    progress.finish();
    std::printf("infer: %zu frame(s) written to %s, %zu skipped, %.2f frames/s (%s, %s)\n", done, out_dir.c_str(),
                skipped, done / std::max(progress.elapsed_s(), 1e-9),
                runner.model() ? runner.model()->name.c_str() : "geometric baseline",
                frames->engine ? frames->engine->device().name.c_str() : "CPU reference");
    if (done > 1)
        std::printf("infer: first frame %.0f ms (load + run), then %.2f frames/s in sequence mode (the next frame is "
                    "read and put through the sensor pipeline while the network runs the current one)\n",
                    first_frame_ms, rate_after_first(done, progress.elapsed_s(), first_frame_ms / 1000));
    if (done == 0) throw Error("no frame could be processed");
    return skipped && args.has("strict") ? 1 : 0;
}

}  // namespace offnet::cli
