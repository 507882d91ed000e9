// Freespace detection of one frame, end to end: files in (image + dense depth or LiDAR scan +
// calib), sensor pipeline, a network of offnet/model.hpp (or the geometric baseline), prediction out. Used by
// `offnet infer`, `eval` and `demo`.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/evaluation.hpp"
#include "offnet/export.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/geometric.hpp"
#include "offnet/network.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct FrameFiles {
    std::string name;    // output stem (the timestamp)
    std::string image;   // 8-bit RGB PNG/JPEG
    std::string depth;   // dense depth uint16 PNG (or empty when lidar is given)
    std::string lidar;   // LiDAR scan (used when depth is empty): .bin, or a .pcd / .ply cloud
    std::string calib;   // calibration file, or a ROS camera_info .yaml/.yml (read_camera_yaml)
    std::string gt;      // ground truth (eval only)
    std::string sparse;  // sparse depth uint16 PNG (optional: a depth-input model's sparse input
                         // when the frame has a dense depth and no scan; ORFD's sparse_depth/)
};

// The depth a depth-input model (FuseNet, RoadSeg with depth) is given: Auto = the model's own
// (FuseNet: sparse, the paper's "RGB + sparse depth" row; RoadSeg: dense).
enum class DepthInput { Auto, Sparse, Dense };

// Why `depth_input` does not apply to `model` ("" when it does): a choice other than Auto needs a
// model with a depth input. `flag` is the option as the caller spells it ("--depth-input",
// "depth_input"). FreespaceRunner refuses the mismatch; the tool and Python check it earlier, with
// their own error types.
std::string depth_input_mismatch(const ModelInfo& model, DepthInput depth_input, const std::string& flag);

struct RunnerOptions {
    bool geometric = false;  // geometric baseline instead of the checkpoint's network
    bool kitti = false;      // KITTI calib / scan / depth conventions instead of ORFD
    int net_width = 1280, net_height = 704;
    bool fp16_storage = false;  // GpuNetworkOptions::fp16_storage (Vulkan device only)
    DepthInput depth_input = DepthInput::Auto;
    GeometricParams geometric_params;
};

struct FrameOutput {
    ImageU8 rgb;                   // the input image (RGB)
    Tensor normals;                // 3 x H x W SNE normals at the sensor resolution
    Prediction prediction;         // class map + probability at the model's output size
    Tensor logits;                 // 1 x 2 x h x w at the model's output size (empty for the geometric model)
    std::vector<StageTime> times;  // sensor stages, then "network" (wall ms)
};

// A frame's files read and decoded (image, depth or scan, calib): the host-side half of a frame,
// which load() can do for frame t+1 on another thread while run() processes frame t.
struct LoadedFrame {
    FrameFiles files;
    ImageU8 rgb;
    Tensor depth;      // H x W metres (dense-depth input)
    PointCloud cloud;  // LiDAR input
    bool has_depth = false;
    Tensor sparse;                  // H x W metres from FrameFiles::sparse (dense-depth frames, sparse-depth models)
    CameraIntrinsics intrinsics;    // true intrinsics (no SNE shift)
    ProjectionParams projection{};  // LiDAR input only
    bool camera_yaml = false;       // calib was a camera_info YAML (no ORFD cy shift)
};

// A frame after the sensor pipeline (rgb/sn network inputs, dense depth, normals): what
// FreespaceRunner::prepare() hands to finish().
struct PreparedFrame {
    ImageU8 rgb;
    CameraIntrinsics intrinsics;  // true intrinsics (no SNE shift)
    FrameResults sensor;
};

// A network's depth input (RoadSeg with depth): depth (H x W metres) * png_scale / 65535, resized
// bilinearly (OpenCV) to the network size, as the published loader does: 1 x 1 x net_h x net_w.
Tensor depth_network_input(const Tensor& depth_m, float png_scale, int net_width, int net_height);

class FreespaceRunner {
public:
    // engine == nullptr: everything on the CPU reference. weights: required unless geometric.
    FreespaceRunner(Engine* engine, const StateDict* weights, const RunnerOptions& options);
    ~FreespaceRunner();
    FrameOutput run(const FrameFiles& files) { return run(load(files)); }
    // Reads the files; thread-safe and independent of the device (for prefetching).
    LoadedFrame load(const FrameFiles& files) const;
    FrameOutput run(LoadedFrame frame) { return finish(prepare(std::move(frame))); }
    // The two halves of run(): the sensor pipeline, then the network (or geometric baseline).
    // prepare() of frame t+1 may run on one thread while finish() of frame t runs on another
    // (sequence pipelining: the device queue is shared under a mutex); prepare() must not run
    // on two threads at once, nor finish().
    PreparedFrame prepare(LoadedFrame frame);
    FrameOutput finish(PreparedFrame frame);
    const RunnerOptions& options() const;
    // The network's description (inputs, output size); nullptr for the geometric baseline.
    const ModelInfo* model() const;
    // The network takes sparse depth (FuseNet by default, or --depth-input sparse).
    bool wants_sparse_depth() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// What run_sequence does with each frame, called in frame order.
struct SequenceCallbacks {
    // Why frame `index` cannot run, found without reading it (a required file is missing), or "".
    // Optional.
    std::function<std::string(size_t index)> unavailable;
    // Reads frame `index` (e.g. runner.load(files[index])). Called on the worker thread, at most
    // one call at a time, while the network runs the frame before.
    std::function<LoadedFrame(size_t index)> load;
    // A frame that ran: its output.
    std::function<void(size_t index, FrameOutput& out)> done;
    // A frame that did not run, with why: unavailable, or an offnet::Error from its load, its run
    // or `done`.
    std::function<void(size_t index, const std::string& why)> skipped;
    // An offnet::Error from a frame's load, run or `done` ends the sequence with that exception
    // (its type kept) instead of skipping the frame.
    bool stop_at_first_error = false;
};

// Sequence mode: runs frames 0 .. count-1 in order. Frame i+1 is read and put through the sensor
// pipeline (load, FreespaceRunner::prepare) on a worker thread while the network runs frame i
// (finish) on this one, so the host's decoding and LiDAR work overlaps the network. A WriteError
// (a full disk is not the frame's fault), DeviceLost (every later frame would fail the same way)
// or Interrupted ends the loop with that exception, as does anything that `skipped` throws or
// that is not an offnet::Error. A SIGINT/SIGTERM (install_interrupt_handlers) is polled between
// frames. The frame being read when the loop ends is abandoned, after its read finishes.
void run_sequence(FreespaceRunner& runner, size_t count, const SequenceCallbacks& callbacks);

}  // namespace offnet
OFFNET_PUBLIC_END
