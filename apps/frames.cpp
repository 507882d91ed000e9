#include "frames.hpp"

#include "app_common.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet::cli {
namespace fs = std::filesystem;

namespace {

FrameJob job_from_frame(const OrfdFrame& f) {
    FrameJob j;
    j.split = f.split;
    j.sequence = f.sequence;
    j.missing = f.missing;
    j.files.name = f.timestamp;
    j.files.image = f.image;
    j.files.calib = f.calib;
    j.files.gt = f.gt;
    if (fs::exists(f.sparse_depth)) j.files.sparse = f.sparse_depth;
    if (fs::exists(f.dense_depth))
        j.files.depth = f.dense_depth;
    else if (fs::exists(f.lidar))
        j.files.lidar = f.lidar;
    else
        j.missing.push_back(f.dense_depth + " (or " + f.lidar + ")");
    return j;
}

// The frames of --frames LIST, in list order.
std::vector<OrfdFrame> frames_of_list(const std::string& list, unsigned required, std::string& label) {
    require_input_file(list, "--frames list");
    std::ifstream in(list);
    std::vector<OrfdFrame> frames;
    std::set<std::string> seen;
    std::string line, keys;
    for (size_t n = 1; std::getline(in, line); ++n) {
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const size_t first = line.find_first_not_of(" \t");
        if (first == std::string::npos || line[first] == '#') continue;
        const size_t last = line.find_last_not_of(" \t");
        // Lexically normal ("a/image_data/../image_data/t.png" is "a/image_data/t.png"), so that a
        // frame named twice by two spellings is found twice; symlinks are kept, as the folder names
        // are the frame's identity.
        const std::string path = fs::path(line.substr(first, last - first + 1)).lexically_normal().string();
        OrfdFrame f;
        try {
            f = orfd_frame_of_file(path, required);
        } catch (const Error& e) {
            throw UsageError("--frames " + list + " line " + std::to_string(n) + ": " + e.what());
        }
        const std::string key = f.split + "/" + f.sequence + "/" + f.timestamp;
        // Scoring a frame twice would weigh it twice in the split's confusion matrix.
        if (!seen.insert(key).second)
            throw UsageError("--frames " + list + " line " + std::to_string(n) + ": frame " + f.sequence + "/" +
                             f.timestamp + " is listed twice");
        keys += key + "\n";
        frames.push_back(std::move(f));
    }
    if (in.bad()) throw Error("--frames " + list + ": read error");
    if (frames.empty()) throw UsageError("--frames " + list + ": lists no frame (one path per line)");
    // Named by the frames it holds, not by where they are mounted: shards of one list on machines
    // that mount the data elsewhere still merge.
    label = "list " + sha256_hex(keys);
    return frames;
}

// A whole decimal number from the environment, or -1 when unset; a UsageError when malformed.
long env_index(const char* name) {
    const char* v = std::getenv(name);
    if (!v) return -1;
    const std::string s = v;
    if (s.empty() || s.size() > 9 || s.find_first_not_of("0123456789") != std::string::npos)
        throw UsageError(std::string("--shard auto: ") + name + "='" + s + "' is not a task index");
    return std::stol(s);
}

}  // namespace

std::vector<FlagSpec> selection_flags() {
    return {{"frames", "LIST", "only the frames of this list (one path to a file of each frame per line)"},
            {"shard", "I/N|auto",
             "only shard I (0-based) of N equal blocks of the frames; auto: from the Slurm array task "
             "or Kubernetes indexed job"},
            {"shard-count", "N", "with --shard auto in a Kubernetes indexed job: the number of shards"}};
}

FrameShard shard_option(const Args& args) {
    if (!args.has("shard")) {
        if (args.has("shard-count")) throw UsageError("--shard-count goes with --shard auto");
        return {};
    }
    const std::string text = args.get("shard");
    if (text != "auto") {
        if (args.has("shard-count")) throw UsageError("--shard-count goes with --shard auto, not --shard I/N");
        try {
            return parse_frame_shard(text);
        } catch (const InvalidArgument& e) {
            throw UsageError(std::string("--") + e.what());  // e.what() starts "shard 'I/N'"
        }
    }
    const int count_flag = args.has("shard-count") ? args.get_int("shard-count", 1, 1, 1000000) : 0;
    const long slurm_id = env_index("SLURM_ARRAY_TASK_ID");
    if (slurm_id >= 0) {
        const long min = env_index("SLURM_ARRAY_TASK_MIN"), count = env_index("SLURM_ARRAY_TASK_COUNT");
        if (min < 0 || count < 1)
            throw UsageError("--shard auto: SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_MIN or "
                             "SLURM_ARRAY_TASK_COUNT is not (an array job sets all three)");
        const long step = env_index("SLURM_ARRAY_TASK_STEP");
        // --array=0-9:2 numbers its tasks 0, 2, 4...: ID - MIN would not be a shard index.
        if (step > 1)
            throw UsageError("--shard auto: the Slurm array has step " + std::to_string(step) +
                             "; submit it as --array=0-(N-1) (or 1-N), without a step");
        if (count_flag && count_flag != count)
            throw UsageError("--shard-count " + std::to_string(count_flag) +
                             " differs from SLURM_ARRAY_TASK_COUNT=" + std::to_string(count));
        const long index = slurm_id - min;
        if (index < 0 || index >= count)
            throw UsageError("--shard auto: SLURM_ARRAY_TASK_ID=" + std::to_string(slurm_id) + " - MIN " +
                             std::to_string(min) + " is not in 0.." + std::to_string(count - 1) +
                             " (an array with gaps, e.g. --array=0,2,5, cannot be shards)");
        return {static_cast<int>(index), static_cast<int>(count)};
    }
    const long k8s = env_index("JOB_COMPLETION_INDEX");
    if (k8s >= 0) {
        if (!count_flag)
            throw UsageError("--shard auto in a Kubernetes indexed job needs --shard-count N (the job's completions)");
        if (k8s >= count_flag)
            throw UsageError("--shard auto: JOB_COMPLETION_INDEX=" + std::to_string(k8s) +
                             " is not below --shard-count " + std::to_string(count_flag));
        return {static_cast<int>(k8s), count_flag};
    }
    throw UsageError("--shard auto: not in a Slurm array job (SLURM_ARRAY_TASK_ID is unset) nor a Kubernetes "
                     "indexed job (JOB_COMPLETION_INDEX is unset); give --shard I/N");
}

std::vector<FrameJob> collect_frames(const Args& args, bool need_gt, FrameSelection* selection) {
    FrameSelection sel;
    sel.shard = shard_option(args);
    std::vector<FrameJob> jobs;
    const int sources = int(args.has("image")) + int(args.has("data")) + int(args.has("frames"));
    if (sources > 1) throw UsageError("give one of --data, --frames and --image/--depth|--lidar/--calib");
    if (args.has("image")) {
        // --cloud / --camera: the ROS-style files, the same slots as --lidar / --calib (the
        // runner reads them by extension).
        if (args.has("cloud") && args.has("lidar")) throw UsageError("give --cloud or --lidar, not both");
        if (args.has("camera") && args.has("calib")) throw UsageError("give --camera or --calib, not both");
        const std::string scan = args.has("cloud") ? args.get("cloud") : args.get("lidar");
        const std::string calib = args.has("camera") ? args.get("camera") : args.get("calib");
        if (calib.empty()) throw UsageError("--image needs --calib (or --camera K.yaml)");
        if (args.has("depth") == !scan.empty())
            throw UsageError("--image needs exactly one of --depth and --lidar (or --cloud)");
        FrameJob j;
        j.files.image = args.get("image");
        j.files.depth = args.get("depth");
        j.files.lidar = scan;
        j.files.sparse = args.get("sparse-depth");
        j.files.calib = calib;
        j.files.gt = args.get("gt");
        j.files.name = fs::path(j.files.image).stem().string();
        for (const auto* p : {&j.files.image, &j.files.depth, &j.files.lidar, &j.files.sparse, &j.files.calib})
            if (!p->empty() && !fs::exists(*p)) j.missing.push_back(*p);
        if (need_gt && (j.files.gt.empty() || !fs::exists(j.files.gt)))
            j.missing.push_back(j.files.gt.empty() ? "(no --gt given)" : j.files.gt);
        sel.split = "frame " + j.files.name;
        sel.data = j.files.image;
        jobs.push_back(j);
    } else {
        const unsigned required = kOrfdImage | kOrfdCalib | (need_gt ? kOrfdGt : 0u);
        std::vector<OrfdFrame> frames;
        if (args.has("frames")) {
            sel.data = args.get("frames");
            frames = frames_of_list(sel.data, required, sel.split);
        } else {
            if (!args.has("data"))
                throw UsageError("give --data PATH (ORFD root or sequence folder), --frames LIST or --image/--calib");
            const std::string split = args.get("split", "testing");
            if (split != "training" && split != "validation" && split != "testing")
                throw UsageError("--split " + split + ": expected training, validation or testing");
            sel.data = args.get("data");
            frames = list_orfd_frames(sel.data, split, required);
            sel.split = frames.front().split.empty() ? "sequence " + frames.front().sequence : split;
        }
        for (const auto& f : frames) jobs.push_back(job_from_frame(f));
    }
    sel.total = jobs.size();
    const auto [begin, end] = shard_range(jobs.size(), sel.shard);
    jobs = std::vector<FrameJob>(jobs.begin() + static_cast<long>(begin), jobs.begin() + static_cast<long>(end));
    if (selection) *selection = sel;
    return jobs;
}

std::vector<FlagSpec> runner_flags() {
    static const std::string size_help = "network input size, " + network_size_rule() + "; default 1280x704";
    return {{"model", "network|geometric",
             "the checkpoint's network (needs --weights; default) or the geometric baseline"},
            {"variant", architecture_placeholder(),
             "random weights of this network instead of --weights (meaningless masks)"},
            {"seed", "N", "seed of --variant's random weights (default 0)"},
            {"depth-input", "sparse|dense", "a depth-input model's depth (FuseNet default sparse, RoadSeg dense)"},
            {"format", "orfd|kitti", "calibration/depth/scan conventions (default orfd)"},
            {"size", "WxH", size_help.c_str()},
            {"fp16-storage", nullptr,
             "store the network's weights and activations as fp16 (fp32 arithmetic; device only)"},
            {"max-angle", "DEG", "geometric: max angle of a normal to the ground plane (default 20)"},
            {"max-height", "M", "geometric: max distance of a point to the plane (default 0.25)"},
            {"ransac-iterations", "N", "geometric: RANSAC iterations (default 200)"}};
}

namespace {

// Each flag that only one kind of model reads is refused with the other, rather than ignored.
void require_flags_apply(const Args& args, bool geometric) {
    if (geometric) {
        for (const char* f : {"weights", "variant", "seed", "depth-input", "fp16-storage"})
            if (args.has(f))
                throw UsageError(std::string("--") + f +
                                 " does not apply to --model geometric (the baseline runs no network)");
        return;
    }
    for (const char* f : {"max-angle", "max-height", "ransac-iterations"})
        if (args.has(f))
            throw UsageError(std::string("--") + f + " applies to --model geometric only (the baseline's thresholds)");
    if (args.has("seed") && !args.has("variant")) throw UsageError("--seed goes with --variant (random weights)");
}

}  // namespace

RunnerOptions runner_options(const Args& args, bool geometric_without_weights) {
    RunnerOptions o;
    const bool no_network_named = !args.has("weights") && !args.has("variant");
    const std::string model =
        args.get("model", geometric_without_weights && no_network_named ? "geometric" : "network");
    // "offnet": the name this flag had when OFF-Net was the only network.
    if (model != "network" && model != "offnet" && model != "geometric") {
        const std::string near = closest_name(model, {"network", "geometric"});
        throw UsageError("--model must be network or geometric, got '" + model + "'" +
                         (near.empty() ? "" : " (did you mean " + near + "?)"));
    }
    o.geometric = model == "geometric";
    require_flags_apply(args, o.geometric);
    const std::string depth_input = args.get("depth-input", "auto");
    if (depth_input != "auto" && depth_input != "sparse" && depth_input != "dense")
        throw UsageError("--depth-input must be sparse or dense, got '" + depth_input + "'");
    o.depth_input = depth_input == "sparse"  ? DepthInput::Sparse
                    : depth_input == "dense" ? DepthInput::Dense
                                             : DepthInput::Auto;
    const std::string format = args.get("format", "orfd");
    if (format != "orfd" && format != "kitti") throw UsageError("--format must be orfd or kitti, got '" + format + "'");
    o.kitti = format == "kitti";
    args.get_size("size", o.net_width, o.net_height);
    o.fp16_storage = args.has("fp16-storage");
    // A network's own size rule is checked on its checkpoint's entries before their data is read
    // (open_frame_runner); the baseline's here.
    if (o.geometric && (o.net_width % 32 || o.net_height % 32 || o.net_width < 32 || o.net_height < 32))
        throw UsageError("--size " + args.get("size") +
                         ": the geometric baseline takes multiples of 32 in both dimensions, e.g. 1280x704");
    o.geometric_params.max_angle_deg =
        static_cast<float>(args.get_double("max-angle", o.geometric_params.max_angle_deg));
    o.geometric_params.max_height_m =
        static_cast<float>(args.get_double("max-height", o.geometric_params.max_height_m));
    o.geometric_params.ransac_iterations =
        args.get_int("ransac-iterations", o.geometric_params.ransac_iterations, 1, kMaxRansacIterations);
    if (!(o.geometric_params.max_angle_deg > 0 && o.geometric_params.max_angle_deg <= 90))
        throw UsageError("--max-angle " + args.get("max-angle") + ": expected degrees in (0, 90]");
    if (!(o.geometric_params.max_height_m > 0))
        throw UsageError("--max-height " + args.get("max-height") + ": expected metres > 0");
    return o;
}

namespace {

int round_to_multiple(int v, int multiple) {
    return std::max(32 + (multiple - 32 % multiple) % multiple, (v + multiple / 2) / multiple * multiple);
}

}  // namespace

void choose_network_size(const Args& args, RunnerOptions& o, const std::vector<FrameJob>& jobs, int size_multiple) {
    const auto first = std::find_if(jobs.begin(), jobs.end(),
                                    [](const FrameJob& j) { return j.missing.empty() && !j.files.image.empty(); });
    if (first == jobs.end()) return;
    const auto [width, height] = image_size(first->files.image);  // the header only
    if (args.has("size")) {
        const double stretch = (double(o.net_width) / o.net_height) / (double(width) / height);
        if (stretch > 1.1 || stretch < 1 / 1.1)
            note("note: --size %dx%d stretches the %dx%d image (aspect ratio %.2f -> %.2f)\n", o.net_width,
                 o.net_height, width, height, double(width) / height, double(o.net_width) / o.net_height);
        return;
    }
    if (width == 1280 && height == 720) return;  // ORFD: the published 1280x704
    o.net_width = round_to_multiple(width, size_multiple);
    o.net_height = round_to_multiple(height, size_multiple);
    note("note: the image is %dx%d: the network runs at %dx%d, its size rounded to a multiple of %d (--size sets "
         "another)\n",
         width, height, o.net_width, o.net_height, size_multiple);
}

void prepare_output_dir(const std::string& dir, const std::string& flag) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir))
        throw UsageError(flag + " " + dir + ": cannot create this output folder (" +
                         (ec ? ec.message() : std::string("a file is in the way")) + ")");
    const std::string probe = dir + "/.offnet-write-probe";
    write_file_atomic(probe, "", flag + " folder");
    std::remove(probe.c_str());
}

void write_frame_outputs(const std::string& dir, const std::string& stem, const FrameOutput& out, bool logits) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw WriteError("output folder " + dir + ": cannot create (" + ec.message() + ")");
    const auto& p = out.prediction;
    const int w = out.rgb.width, h = out.rgb.height;
    ImageU8 mask = class_mask_picture(p.class_map, p.w4, p.h4, w, h);
    write_image(dir + "/" + stem + "_mask.png", mask);
    write_image(dir + "/" + stem + "_prob.png", probability_picture(p.probability, p.w4, p.h4, w, h));
    write_image(dir + "/" + stem + "_overlay.png", overlay_picture(out.rgb, normals_to_rgb_image(out.normals), mask));
    if (logits && out.logits.numel()) save_npy(dir + "/" + stem + "_logits.npy", out.logits);
}

void for_each_frame(FreespaceRunner& runner, const std::vector<FrameJob>& jobs,
                    const std::function<void(const FrameJob&, FrameOutput&)>& each,
                    const std::function<void(const FrameJob&, const std::string&)>& skip) {
    SequenceCallbacks c;
    c.unavailable = [&](size_t i) { return jobs[i].missing.empty() ? std::string() : "missing " + jobs[i].missing[0]; };
    c.load = [&](size_t i) { return runner.load(jobs[i].files); };
    c.done = [&](size_t i, FrameOutput& out) {
        if (verbosity() == Verbosity::Verbose) {
            std::string times;
            char piece[96];
            for (const auto& t : out.times) {
                std::snprintf(piece, sizeof piece, " %s %.1f ms;", t.stage.c_str(), t.ms);
                times += piece;
            }
            detail("frame %s:%s\n", jobs[i].files.name.c_str(), times.c_str());
        }
        each(jobs[i], out);
    };
    c.skipped = [&](size_t i, const std::string& why) { skip(jobs[i], why); };
    run_sequence(runner, jobs.size(), c);
}

double rate_after_first(size_t frames, double total_s, double first_frame_s) {
    return frames > 1 ? double(frames - 1) / std::max(total_s - first_frame_s, 1e-9) : 0.0;
}

static double now_s() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Progress::Progress(size_t total, const char* what)
    : total_(total), what_(what), tty_(isatty(STDERR_FILENO)), start_(now_s()) {
    // The first frame also pays the driver's one-time kernel compiles: say so before it starts.
    if (verbosity() == Verbosity::Quiet || total_ == 0) return;
    std::fprintf(stderr,
                 tty_ ? "%s 0/%zu: the first frame (it includes the driver's kernel compiles) ..."
                      : "%s 0/%zu: the first frame (it includes the driver's kernel compiles) ...\n",
                 what_, total_);
    std::fflush(stderr);
}

double Progress::elapsed_s() const { return now_s() - start_; }

std::string runner_phase(const RunnerOptions& o, const StateDict* weights, const Engine* engine) {
    const std::string model = o.geometric || !weights ? "the geometric baseline" : identify_model(*weights).name;
    return "recording " + model + " at " + std::to_string(o.net_width) + "x" + std::to_string(o.net_height) +
           (engine ? " on " + engine->device().name + " (builds its pipelines)" : " on the CPU reference");
}

std::unique_ptr<FrameRunner> open_frame_runner(const Args& args, RunnerOptions& options,
                                               const std::vector<FrameJob>& jobs,
                                               const std::function<void()>& before_device) {
    auto out = std::make_unique<FrameRunner>();
    if (!options.geometric)
        out->weights = load_weights(args, args.has("variant"), [&](const ModelInfo& info) {
            if (args.has("size")) check_size_flag(info, options.net_width, options.net_height);
        });
    const StateDict* weights = options.geometric ? nullptr : &out->weights;
    int size_multiple = 32;  // the geometric baseline's
    if (weights) {
        const ModelInfo info = identify_model(*weights);
        const std::string mismatch = depth_input_mismatch(info, options.depth_input, "--depth-input");
        if (!mismatch.empty()) throw UsageError(mismatch);
        size_multiple = info.size_multiple;
    }
    choose_network_size(args, options, jobs, size_multiple);
    if (before_device) before_device();
    if (!wants_cpu(args)) out->engine = std::make_unique<Engine>(device_options(args));
    if (out->engine) describe_device(out->engine->device());
    Phase recording(runner_phase(options, weights, out->engine.get()));
    out->runner = std::make_unique<FreespaceRunner>(out->engine.get(), weights, options);
    recording.done();
    return out;
}

Phase::Phase(std::string what) : what_(std::move(what)), tty_(isatty(STDERR_FILENO)), start_(now_s()) {
    if (verbosity() == Verbosity::Quiet) return;
    std::fprintf(stderr, tty_ ? "%s ..." : "%s ...\n", what_.c_str());
    std::fflush(stderr);
}

void Phase::done(const std::string& result) {
    if (!open_) return;
    open_ = false;
    if (verbosity() == Verbosity::Quiet) return;
    std::fprintf(stderr, "%s%s: %.1f s%s%s\n", tty_ ? "\r" : "", what_.c_str(), now_s() - start_,
                 result.empty() ? "" : ", ", result.c_str());
    std::fflush(stderr);
}

Phase::~Phase() {
    if (open_ && tty_ && verbosity() != Verbosity::Quiet) std::fprintf(stderr, "\n");
}

void Progress::step(const std::string& name) {
    ++processed_;
    report(name, false);
}

void Progress::skipped(const std::string& name) { report(name, true); }

// frames/s and the ETA count processed frames only: a skipped frame takes no network time, and
// counting it made a run of skips report thousands of frames a second.
void Progress::report(const std::string& name, bool skipped) {
    ++done_;
    if (verbosity() == Verbosity::Quiet) return;
    const double el = elapsed_s(), fps = processed_ / std::max(el, 1e-9);
    char rate[64] = "no frame processed yet";
    if (processed_ > 0)
        std::snprintf(rate, sizeof rate, "%.2f frames/s, ETA %.0f s", fps, (total_ - done_) / std::max(fps, 1e-9));
    if (tty_) {
        const int width = 30, filled = static_cast<int>(width * done_ / std::max<size_t>(total_, 1));
        std::fprintf(stderr, "\r\033[K%s [%s%s] %zu/%zu %s", what_, std::string(filled, '#').c_str(),
                     std::string(width - filled, ' ').c_str(), done_, total_, rate);
    } else {
        std::fprintf(stderr, "%s %zu/%zu %s%s (%s)\n", what_, done_, total_, name.c_str(), skipped ? " skipped" : "",
                     rate);
    }
    std::fflush(stderr);
}

void Progress::finish() {
    if (tty_ && verbosity() != Verbosity::Quiet) std::fprintf(stderr, "\n");
}

}  // namespace offnet::cli
