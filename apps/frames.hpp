// Frame sources and per-frame output writing shared by infer, eval and demo.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "cli.hpp"
#include "offnet/freespace.hpp"
#include "offnet/orfd_dataset.hpp"

namespace offnet::cli {

struct FrameJob {
    FrameFiles files;
    std::string sequence;
    std::vector<std::string> missing;  // required files that do not exist (frame is skipped)
};

// One frame from --image/--depth|--lidar/--calib, or every frame under --data PATH (an ORFD root
// with --split, or a sequence folder). `need_gt` adds the ground truth to the required files.
std::vector<FrameJob> collect_frames(const Args& args, bool need_gt);

// RunnerOptions from --model, --format, --size and the geometric thresholds.
RunnerOptions runner_options(const Args& args);
std::vector<FlagSpec> runner_flags();  // --model --format --size --max-angle ...

// Creates `dir` (for `flag`, e.g. "--out") and checks a file can be written there: a bad output
// folder is a usage error before any frame runs, not a failure after the first one.
void prepare_output_dir(const std::string& dir, const std::string& flag);

// Writes <dir>/<stem>_mask.png, _prob.png, _overlay.png (+ _logits.npy) at the image's size.
void write_frame_outputs(const std::string& dir, const std::string& stem, const FrameOutput& out, bool logits);

// Sequence mode: runs `each` on every job whose files exist, reading, decoding and putting frame
// i+1 through the sensor pipeline (FreespaceRunner::prepare) on a second thread while the network
// runs frame i (FreespaceRunner::finish). A job with missing files, or whose
// load or run throws an offnet::Error, goes to `skip` with the reason; a WriteError (full disk),
// DeviceLost or an interrupt (SIGINT/SIGTERM, checked between frames) ends the loop with that
// exception.
void for_each_frame(FreespaceRunner& runner, const std::vector<FrameJob>& jobs,
                    const std::function<void(const FrameJob&, FrameOutput&)>& each,
                    const std::function<void(const FrameJob&, const std::string&)>& skip);

// Progress on a terminal (a bar with frames/s and ETA), plain lines otherwise.
// Frames/s of a sequence after its first frame (whose pipeline recording and JIT warm-up it
// leaves out); 0 for fewer than two frames.
double rate_after_first(size_t frames, double total_s, double first_frame_s);

class Progress {
public:
    Progress(size_t total, const char* what);
    void step(const std::string& name);
    void finish();
    double elapsed_s() const;

private:
    size_t total_, done_ = 0;
    const char* what_;
    bool tty_;
    double start_;
};

}  // namespace offnet::cli
