// offnet eval: the published test protocol (spec section 5) over an ORFD split, a frame list or a
// shard of either, with per-frame records that a killed run resumes from.
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <filesystem>
#include <memory>
#include <set>

#include "app_common.hpp"
#include "eval_records.hpp"
#include "eval_report.hpp"
#include "frames.hpp"
#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet::cli {
namespace {

namespace fs = std::filesystem;

Json run_options(const RunnerOptions& opt) {
    Json o;
    o["format"] = opt.kitti ? "kitti" : "orfd";
    if (opt.geometric) {
        o["max_angle_deg"] = opt.geometric_params.max_angle_deg;
        o["max_height_m"] = opt.geometric_params.max_height_m;
        o["ransac_iterations"] = opt.geometric_params.ransac_iterations;
    } else {
        o["depth_input"] = opt.depth_input == DepthInput::Sparse  ? "sparse"
                           : opt.depth_input == DepthInput::Dense ? "dense"
                                                                  : "auto";
        o["fp16_storage"] = opt.fp16_storage;
    }
    return o;
}

std::string utc_now() {
    char buf[32];
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

std::string host_name() {
    char buf[256] = {};
    return gethostname(buf, sizeof buf - 1) == 0 ? std::string(buf) : std::string();
}

// Where the records go: --records F (a new file) or --resume F (continue it; created when absent,
// so a requeued array task can use the same command line).
struct RecordsPlan {
    std::string path;
    bool resume = false;
};

RecordsPlan records_plan(const Args& args) {
    RecordsPlan p;
    if (args.has("resume")) {
        p.path = args.get("resume");
        p.resume = true;
        if (args.has("records") && args.get("records") != p.path)
            throw UsageError("--resume " + p.path + " appends to that file: drop --records " + args.get("records"));
    } else if (args.has("records")) {
        p.path = args.get("records");
    }
    if (p.path.empty()) return p;
    const std::string flag = p.resume ? "--resume" : "--records";
    // Records are appended to a regular file on disk: /dev/full or a FIFO is no place for them.
    std::error_code ec;
    const bool exists = fs::exists(p.path, ec);
    if (exists && !fs::is_regular_file(p.path, ec))
        throw UsageError(flag + " " + p.path + ": not a regular file (records are appended to a file on disk)");
    if (!p.resume && exists && fs::file_size(p.path, ec) > 0)
        throw UsageError("--records " + p.path + " exists: continue it with --resume " + p.path + ", or remove it");
    require_output_location(p.path, flag);
    return p;
}

Protocol protocol_of(const Args& args) {
    const std::string name = args.get("protocol", "official");
    if (name != "official" && name != "full") throw UsageError("--protocol must be official or full");
    return name == "official" ? Protocol::Official : Protocol::Full;
}

// What identifies the run (records of another run are refused by it) and heads its summary.
EvalSummary summary_of_run(const Args& args, const RunnerOptions& opt, const ModelInfo* model,
                           const FrameSelection& selection, Protocol protocol, const Engine* engine) {
    EvalSummary summary;
    summary.identity.model = model ? model->architecture : "geometric";
    summary.identity.weights_sha256 = opt.geometric ? "" : weights_identity(args);
    summary.identity.width = opt.net_width;
    summary.identity.height = opt.net_height;
    summary.identity.protocol = protocol_name(protocol);
    summary.identity.split = selection.split;
    summary.identity.frames_total = selection.total;
    summary.identity.options = run_options(opt);
    summary.model_name = model ? model->name : "geometric baseline";
    // A model the paper scored on sparse and on dense depth: the row of the depth it is given.
    const bool dense = model && model->dense_depth_paper_row &&
                       (opt.depth_input == DepthInput::Dense ||
                        (opt.depth_input == DepthInput::Auto && !model->sparse_depth_by_default));
    if (dense) {
        summary.paper_row = *model->dense_depth_paper_row;
        summary.paper_label = "paper " + model->dense_depth_paper_name;
    } else if (model && model->paper_row) {
        summary.paper_row = *model->paper_row;
        summary.paper_label = "paper " + model->paper_name;
    }
    summary.shards = {selection.shard};
    summary.device = engine ? engine->device().name : "the CPU reference";
    summary.info = {{"tool", tool_json()},
                    {"data", selection.data},
                    {"weights", opt.geometric
                                    ? Json(nullptr)
                                    : Json(args.has("weights") ? args.get("weights") : weights_identity(args))},
                    {"host", host_name()},
                    {"started", utc_now()}};
    return summary;
}

// --resume: the frames its records hold, added to `summary`, after checking that they are this
// run's (identity, shard, frames); `keep_bytes` is where the writer goes on (a torn tail is dropped).
std::set<std::string> resume_from_records(const RecordsPlan& records, const std::vector<FrameJob>& jobs,
                                          const FrameSelection& selection, EvalSummary& summary, uint64_t& keep_bytes) {
    std::set<std::string> done;
    keep_bytes = 0;
    if (!records.resume || !fs::exists(records.path)) return done;
    const RecordFile rf = read_records(records.path);
    keep_bytes = rf.complete_bytes;
    if (!rf.runs.empty()) {
        require_same_identity(rf.runs.front().identity, records.path, summary.identity, "this run",
                              "--resume " + records.path);
        const FrameShard s = rf.runs.front().shard;
        if (s.index != selection.shard.index || s.count != selection.shard.count)
            throw Error("--resume " + records.path + ": recorded as shard " + std::to_string(s.index) + "/" +
                        std::to_string(s.count) + ", this run is shard " + std::to_string(selection.shard.index) + "/" +
                        std::to_string(selection.shard.count));
    }
    std::set<std::string> mine;
    for (const auto& j : jobs) mine.insert(frame_key(j.split, j.sequence, j.files.name));
    for (const auto& f : rf.frames) {
        if (!mine.count(f.key()))
            throw Error("--resume " + records.path + ": recorded frame " + f.key() +
                        " is not one of this run's frames (another data set or shard?)");
        summary.add(f);
        done.insert(f.key());
    }
    if (rf.truncated_tail)
        note("eval: %s: ignored a torn last line (the frame in flight when it stopped)\n", records.path.c_str());
    note("eval: resuming %s: %zu of %zu frame(s) already recorded\n", records.path.c_str(), done.size(), jobs.size());
    return done;
}

// The records file from `keep_bytes` on, headed by this run's header line.
std::unique_ptr<RecordWriter> open_records(const RecordsPlan& records, uint64_t keep_bytes, const EvalSummary& summary,
                                           const FrameSelection& selection) {
    auto writer = std::make_unique<RecordWriter>(records.path, keep_bytes);
    RecordRun header;
    header.identity = summary.identity;
    header.shard = selection.shard;
    header.model_name = summary.model_name;
    header.paper_row = summary.paper_row;
    header.paper_label = summary.paper_label;
    header.device = summary.device;
    header.info = summary.info;
    writer->append(run_header(header));
    return writer;
}

// One frame's scores under both protocols (so one set of records answers either), and with
// --masks its pictures.
FrameResult score_frame_job(const Args& args, const FrameJob& j, const FrameOutput& out) {
    ImageU8 gt = read_rgb(j.files.gt);
    // A label of another size would be resampled onto the prediction and scored as if it were this
    // frame's: a wrong answer, not a result.
    require(gt.width == out.rgb.width && gt.height == out.rgb.height,
            "label " + j.files.gt + " is " + std::to_string(gt.width) + "x" + std::to_string(gt.height) +
                ", its image is " + std::to_string(out.rgb.width) + "x" + std::to_string(out.rgb.height));
    const auto& p = out.prediction;
    FrameResult r;
    r.split = j.split;
    r.sequence = j.sequence;
    r.frame = j.files.name;
    r.official = score_frame(p.class_map, p.w4, p.h4, gt, Protocol::Official);
    r.full = score_frame(p.class_map, p.w4, p.h4, gt, Protocol::Full);
    if (args.has("masks")) {
        // The same full-resolution mask picture as `offnet infer`, plus the raw class map at the
        // network's output size (0/255) for independent scoring scripts.
        const std::string dir = args.get("masks");
        write_frame_outputs(dir, j.files.name, out, false);
        write_image(dir + "/class/" + j.files.name + ".png", class_mask_picture(p.class_map, p.w4, p.h4, p.w4, p.h4));
    }
    return r;
}

}  // namespace

int run_eval(const Args& args) {
    RunnerOptions opt = runner_options(args);
    const Protocol protocol = protocol_of(args);
    FrameSelection selection;
    std::vector<FrameJob> jobs = collect_frames(args, true, &selection);
    const RecordsPlan records = records_plan(args);
    if (args.has("json")) require_output_location(args.get("json"), "--json");
    const std::unique_ptr<FrameRunner> frames = open_frame_runner(args, opt, jobs, [&] {
        if (args.has("masks")) prepare_output_dir(args.get("masks") + "/class", "--masks");
    });
    FreespaceRunner& runner = *frames->runner;
    EvalSummary summary = summary_of_run(args, opt, runner.model(), selection, protocol, frames->engine.get());
    // Frames already in the records (--resume) count as done, scored or skipped.
    std::set<std::string> done;
    std::unique_ptr<RecordWriter> writer;
    if (!records.path.empty()) {
        uint64_t keep = 0;
        done = resume_from_records(records, jobs, selection, summary, keep);
        writer = open_records(records, keep, summary, selection);
    }
    std::vector<FrameJob> todo;
    for (const auto& j : jobs)
        if (!done.count(frame_key(j.split, j.sequence, j.files.name))) todo.push_back(j);

    const auto record = [&](const FrameResult& r) {
        if (writer) writer->append(frame_record(r));
        summary.add(r);
    };
    Progress progress(todo.size(), "eval");
    double scoring_s = 0;
    for_each_frame(
        runner, todo,
        [&](const FrameJob& j, FrameOutput& out) {
            record(score_frame_job(args, j, out));
            ++summary.scored_this_run;
            scoring_s = progress.elapsed_s();
            progress.step(j.files.name);
        },
        [&](const FrameJob& j, const std::string& why) {
            if (args.has("strict")) throw Error("frame " + j.files.name + ": " + why + " (--strict)");
            std::fprintf(stderr, "skipping frame %s: %s\n", j.files.name.c_str(), why.c_str());
            FrameResult r;
            r.split = j.split;
            r.sequence = j.sequence;
            r.frame = j.files.name;
            r.skipped = why;
            record(r);
            progress.skipped(j.files.name);
        });
    progress.finish();
    // Frames/s over the frames scored now: time up to the last scored frame, not the skips after it.
    summary.seconds = scoring_s;
    if (jobs.empty()) {
        note("eval: shard %d/%d of %zu frame(s) is empty: nothing to score\n", selection.shard.index,
             selection.shard.count, selection.total);
    } else if (summary.scored == 0) {
        throw Error("no frame could be scored (" + std::to_string(summary.skipped.size()) + " skipped)");
    }
    print_eval_table(summary, "eval");
    if (args.has("json")) write_json_report(args.get("json"), eval_report_json(summary));
    return 0;
}

}  // namespace offnet::cli
