// offnet eval: the published test protocol (spec section 5) over an ORFD split.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "app_common.hpp"
#include "frames.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet::cli {
namespace {

void print_row(const char* name, const Metrics& m) {
    std::printf("  %-22s %8.2f %9.2f %7.2f %8.2f %7.2f\n", name, 100 * m.accuracy, 100 * m.precision, 100 * m.recall,
                100 * m.f_score, 100 * m.iou);
}

std::string metrics_json(const Metrics& m) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "\"accuracy\": %.12g, \"precision\": %.12g, \"recall\": %.12g, \"f_score\": %.12g, \"iou\": %.12g",
                  m.accuracy, m.precision, m.recall, m.f_score, m.iou);
    return buf;
}

std::string confusion_json(const Confusion& c) {
    return "[[" + std::to_string(c.tn) + ", " + std::to_string(c.fp) + "], [" + std::to_string(c.fn) + ", " +
           std::to_string(c.tp) + "]]";
}

}  // namespace

int run_eval(const Args& args) {
    RunnerOptions opt = runner_options(args);
    const std::string proto_s = args.get("protocol", "official");
    if (proto_s != "official" && proto_s != "full") throw UsageError("--protocol must be official or full");
    const Protocol protocol = proto_s == "official" ? Protocol::Official : Protocol::Full;
    std::vector<FrameJob> jobs = collect_frames(args, true);
    if (args.has("masks")) prepare_output_dir(args.get("masks") + "/class", "--masks");
    StateDict weights;
    if (!opt.geometric) weights = load_weights(args, false);
    std::unique_ptr<Engine> engine;
    if (!wants_cpu(args)) engine = std::make_unique<Engine>(device_options(args));
    FreespaceRunner runner(engine.get(), opt.geometric ? nullptr : &weights, opt);

    Confusion total;
    std::map<std::string, Confusion> per_sequence;
    std::map<std::string, int> per_sequence_frames;
    std::vector<std::string> skipped;
    Progress progress(jobs.size(), "eval");
    for_each_frame(
        runner, jobs,
        [&](const FrameJob& j, FrameOutput& out) {
            ImageU8 gt = read_rgb(j.files.gt);
            // A label of another size would be resampled onto the prediction and scored as if it
            // were this frame's: a wrong answer, not a result.
            require(gt.width == out.rgb.width && gt.height == out.rgb.height,
                    "label " + j.files.gt + " is " + std::to_string(gt.width) + "x" + std::to_string(gt.height) +
                        ", its image is " + std::to_string(out.rgb.width) + "x" + std::to_string(out.rgb.height));
            Confusion c = score_frame(out.prediction.class_map, out.prediction.w4, out.prediction.h4, gt, protocol);
            total += c;
            per_sequence[j.sequence] += c;
            per_sequence_frames[j.sequence]++;
            if (args.has("masks")) {
                // The same full-resolution mask picture as `offnet infer`, plus the raw class map
                // at the network's output size (0/255) for independent scoring scripts.
                const std::string dir = args.get("masks");
                write_frame_outputs(dir, j.files.name, out, false);
                const auto& p = out.prediction;
                write_image(dir + "/class/" + j.files.name + ".png",
                            class_mask_picture(p.class_map, p.w4, p.h4, p.w4, p.h4));
            }
            progress.step(j.files.name);
        },
        [&](const FrameJob& j, const std::string& why) {
            if (args.has("strict")) throw Error("frame " + j.files.name + ": " + why + " (--strict)");
            std::fprintf(stderr, "skipping frame %s: %s\n", j.files.name.c_str(), why.c_str());
            skipped.push_back(j.files.name);
            progress.step(j.files.name);
        });
    progress.finish();
    const size_t frames = jobs.size() - skipped.size();
    if (frames == 0) throw Error("no frame could be scored (" + std::to_string(skipped.size()) + " skipped)");
    const Metrics m = compute_metrics(total);
    const double fps = frames / std::max(progress.elapsed_s(), 1e-9);
    const ModelInfo* model = runner.model();
    const std::string model_name = model ? model->name : "geometric baseline";
    std::printf("\noffnet eval: %s, protocol %s, %zu frame(s) scored, %zu skipped, %.2f frames/s on %s\n",
                model_name.c_str(), protocol_name(protocol), frames, skipped.size(), fps,
                engine ? engine->device().name.c_str() : "the CPU reference");
    std::printf("  %-22s %8s %9s %7s %8s %7s\n", "", "accuracy", "precision", "recall", "F-score", "IoU");
    print_row("this run", m);
    // The model's own row of the ORFD paper's table (ORFD test split, 1280x704).
    if (model && model->paper_row) {
        const PaperRow& r = *model->paper_row;
        const std::string label = "paper " + (model->kind == ModelKind::OffNet ? std::string("OFF-Net") : model->name);
        std::printf("  %-22s %8.2f %9.2f %7.2f %8.2f %7.2f\n", label.c_str(), r.accuracy, r.precision, r.recall,
                    r.f_score, r.iou);
    } else {
        std::printf("  (no row of the ORFD paper for %s)\n", model_name.c_str());
    }
    if (per_sequence.size() > 1 || !per_sequence.begin()->first.empty())
        for (const auto& [seq, c] : per_sequence) print_row(("  " + seq).c_str(), compute_metrics(c));
    std::printf("  confusion (rows ground truth, columns prediction):\n");
    std::printf("               pred 0        pred 1\n  gt 0  %12llu  %12llu\n  gt 1  %12llu  %12llu\n",
                (unsigned long long)total.tn, (unsigned long long)total.fp, (unsigned long long)total.fn,
                (unsigned long long)total.tp);
    if (args.has("json")) {
        std::ostringstream f;
        f << "{" << metrics_json(m) << ", \"confusion\": " << confusion_json(total) << ", \"frames\": " << frames
          << ", \"skipped\": " << skipped.size() << ", \"protocol\": \"" << protocol_name(protocol)
          << "\", \"model\": \"" << (model ? model->architecture : std::string("geometric"))
          << "\", \"frames_per_second\": " << fps << ", \"sequences\": {";
        bool first = true;
        for (const auto& [seq, c] : per_sequence) {
            f << (first ? "" : ", ") << "\"" << seq << "\": {" << metrics_json(compute_metrics(c))
              << ", \"confusion\": " << confusion_json(c) << ", \"frames\": " << per_sequence_frames[seq] << "}";
            first = false;
        }
        f << "}, \"skipped_frames\": [";
        for (size_t i = 0; i < skipped.size(); ++i) f << (i ? ", " : "") << "\"" << skipped[i] << "\"";
        f << "]}\n";
        write_file_atomic(args.get("json"), f.str(), "JSON report");
    }
    return 0;
}

}  // namespace offnet::cli
