// Frame sources and per-frame output writing shared by infer, eval and demo.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cli.hpp"
#include "offnet/freespace.hpp"
#include "offnet/orfd_dataset.hpp"

namespace offnet::cli {

struct FrameJob {
    FrameFiles files;
    std::string split;  // "" for a sequence folder or a single frame
    std::string sequence;
    std::vector<std::string> missing;  // required files that do not exist (frame is skipped)
};

// Which frames a run takes: its shard of the split or list, and what to call that split in a
// report (compared before runs are merged).
struct FrameSelection {
    FrameShard shard;
    size_t total = 0;   // frames of the split or list before sharding
    std::string split;  // "testing", "sequence <name>", "list <sha256 of its frames>", "frame <name>"
    std::string data;   // --data, --frames or --image as given
};

// One frame from --image/--depth|--lidar/--calib, or the frames under --data PATH (an ORFD root
// with --split, or a sequence folder), or those of --frames LIST (a text file, one path to any
// file of a frame per line, e.g. ROOT/testing/seq/image_data/<ts>.png; relative to the current
// folder; blank lines and # comments ignored). Then only shard --shard I/N of them (or --shard
// auto: the Slurm array task or Kubernetes indexed job, see shard_option). `need_gt` adds the
// ground truth to the required files.
std::vector<FrameJob> collect_frames(const Args& args, bool need_gt, FrameSelection* selection = nullptr);

// --shard I/N | auto [--shard-count N]; {0, 1} without --shard. auto: I = SLURM_ARRAY_TASK_ID -
// SLURM_ARRAY_TASK_MIN of N = SLURM_ARRAY_TASK_COUNT, or I = JOB_COMPLETION_INDEX of
// N = --shard-count; outside both a UsageError.
FrameShard shard_option(const Args& args);
std::vector<FlagSpec> selection_flags();  // --frames --shard --shard-count

// RunnerOptions from --model, --format, --size and the geometric thresholds. A flag that does
// not apply to the chosen model (--weights with the geometric baseline, --max-angle with a
// network) is a UsageError. `geometric_without_weights`: no --model, --weights or --variant means
// the geometric baseline (demo) rather than a missing --weights.
RunnerOptions runner_options(const Args& args, bool geometric_without_weights = false);
std::vector<FlagSpec> runner_flags();  // --model --format --size --max-angle ...

// The network size when --size is not given: ORFD's 1280x720 images keep the published
// 1280x704; an image of another size (KITTI's 1242x375, a user's camera) runs at its own size
// rounded to the model's multiple (1248x384), and a note says so. With --size, a note says when
// it stretches the first image's aspect ratio by more than 10%. The first frame that has an
// image decides.
void choose_network_size(const Args& args, RunnerOptions& options, const std::vector<FrameJob>& jobs,
                         int size_multiple);

// Creates `dir` (for `flag`, e.g. "--out") and checks a file can be written there: a bad output
// folder is a usage error before any frame runs, not a failure after the first one.
void prepare_output_dir(const std::string& dir, const std::string& flag);

// Writes <dir>/<stem>_mask.png, _prob.png, _overlay.png (+ _logits.npy) at the image's size.
void write_frame_outputs(const std::string& dir, const std::string& stem, const FrameOutput& out, bool logits);

// Sequence mode (offnet::run_sequence) over `jobs`: a job with missing files, or whose load or run
// throws an offnet::Error, goes to `skip` with the reason; with --verbose each frame's stage times
// are printed.
void for_each_frame(FreespaceRunner& runner, const std::vector<FrameJob>& jobs,
                    const std::function<void(const FrameJob&, FrameOutput&)>& each,
                    const std::function<void(const FrameJob&, const std::string&)>& skip);

// Progress on a terminal (a bar with frames/s and ETA), plain lines otherwise.
// Frames/s of a sequence after its first frame (whose pipeline recording and JIT warm-up it
// leaves out); 0 for fewer than two frames.
double rate_after_first(size_t frames, double total_s, double first_frame_s);

// One step of long work outside the frame loop (loading weights, recording a network and
// compiling its shaders, a validate part, a bench round), on stderr unless --quiet: "WHAT ..." as
// it starts, "WHAT: 1.2 s" when done() is called. On a tty the end overwrites the start line; a
// pipe or a log gets both as plain lines. Destroyed without done() (an exception): the line ends.
class Phase {
public:
    explicit Phase(std::string what);
    ~Phase();
    Phase(const Phase&) = delete;
    Phase& operator=(const Phase&) = delete;
    // `result` goes after the time ("2.3 s, 4410 ms a frame").
    void done(const std::string& result = "");

private:
    std::string what_;
    bool tty_, open_ = true;
    double start_;
};

// "recording OFF-Net (MiT-b2) at 1280x704 on DEVICE (shader compiles)": the Phase of building a
// FreespaceRunner, the longest wait before the first frame.
std::string runner_phase(const RunnerOptions& options, const StateDict* weights, const Engine* engine);

// What infer and eval run their frames with: the weights (none for the geometric baseline), the
// device (none for --device cpu) and the runner built on them. Held by pointer: the runner keeps
// the addresses of the other two.
struct FrameRunner {
    StateDict weights;
    std::unique_ptr<Engine> engine;
    std::unique_ptr<FreespaceRunner> runner;
};
// Loads --weights (or --variant's random ones) and checks the flags against the model it holds
// (--depth-input on a model without a depth input is a UsageError), chooses the network size for
// `jobs` (into `options`), runs `before_device` (the output folders: made only once the weights
// are known to fit the flags, before the slow part), opens the device and builds the runner, the
// last under a Phase line.
std::unique_ptr<FrameRunner> open_frame_runner(const Args& args, RunnerOptions& options,
                                               const std::vector<FrameJob>& jobs,
                                               const std::function<void()>& before_device = {});

class Progress {
public:
    Progress(size_t total, const char* what);
    void step(const std::string& name);     // a frame processed
    void skipped(const std::string& name);  // a frame skipped: counted, but not in frames/s
    void finish();
    double elapsed_s() const;

private:
    void report(const std::string& name, bool skipped);
    size_t total_, done_ = 0, processed_ = 0;
    const char* what_;
    bool tty_;
    double start_;
};

}  // namespace offnet::cli
