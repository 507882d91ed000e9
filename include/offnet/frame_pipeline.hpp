// The per-frame sensor pipeline (spec sections 1, 3, 4): LiDAR scan (or a dense depth map) ->
// sparse depth -> dense depth -> SNE normals at the sensor resolution -> network inputs rgb and
// sn (1 x 3 x H x W at the network size). FramePipeline runs it on a Vulkan device, with the
// command sequences recorded once per input size and replayed per frame; CpuFramePipeline is its
// twin on the CPU references (reference/ops), with the same API, so the two can be compared stage by
// stage (offnet validate, tests/test_sensor_gpu.cpp).
//
// GPU structure: sequence "project" (points -> sparse, and the rgb preparation, which needs no
// depth) runs on the device while the host triangulates the points (Qhull, as SciPy: see
// reference/ops/depth_completion.cpp); then sequence "frame" (rasterize -> SNE -> normals resize).
// Point and triangle counts live in their buffers, so the sequences replay for any scan up to
// the recorded capacity (a larger one re-records with a bigger capacity). With a dense-depth
// input only "frame" runs, and it prepares rgb too.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/network.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct FrameConfig {
    int width = 1280, height = 720;     // sensor (depth) resolution
    CameraIntrinsics intrinsics;        // for SNE (fx, fy, cx, cy as read; see shift_cy_by_8)
    bool shift_cy_by_8 = true;          // ORFD loader quirk (false for KITTI)
    ProjectionParams projection{};      // LiDAR input only; its width/height must equal the above
    int net_width = 0, net_height = 0;  // network size (multiples of 32); 0 = no rgb/sn stage
    bool compute_normals = true;        // false: stop after dense depth (no normals, rgb, sn)
    SneOptions sne;                     // which published SNE (ORFD's by default)
};

// Exactly one of lidar / dense_depth. rgb (HWC RGB, any size) is optional; without it the rgb
// output stays empty.
struct FrameInputs {
    const PointCloud* lidar = nullptr;
    const Tensor* dense_depth = nullptr;  // H x W metres
    const ImageU8* rgb = nullptr;
};

struct FrameResults {
    Tensor sparse;   // H x W metres, 0 = no point (empty for a dense-depth input)
    Tensor dense;    // H x W metres, 0 outside the hull
    Tensor normals;  // 3 x H x W (nx, ny, nz), sensor resolution
    Tensor rgb;      // 1 x 3 x net_height x net_width (empty without rgb or net size)
    Tensor sn;       // 1 x 3 x net_height x net_width (empty without net size)
    // GPU: device timestamps per stage, plus "triangulate (host)" wall time; CPU: wall time.
    std::vector<StageTime> stage_times;
    // GPU: the shader variants each stage dispatched, by stage (as stage_times); CPU: empty.
    std::map<std::string, std::string> stage_variants;
};

// The largest image (or network) size the tool takes: 2^26 pixels (8192x8192) and 16384 on a
// side, far past any camera; a larger size would only fail later, deep in an allocation.
// InvalidArgument "<what> WxH: at most ..." otherwise (and for a size not positive).
void require_image_size(int width, int height, const std::string& what);

// Checks a config (sizes, projection size, net size multiple of 16); Error naming the problem.
void check_frame_config(const FrameConfig& config);

class FramePipeline {
public:
    FramePipeline(Engine& engine, const FrameConfig& config);
    ~FramePipeline();
    FramePipeline(const FramePipeline&) = delete;
    FramePipeline& operator=(const FramePipeline&) = delete;
    const FrameConfig& config() const;
    // Runs one frame. The intermediate results are downloaded only when `intermediates` is true
    // (sparse, dense, normals); rgb and sn always are.
    FrameResults run(const FrameInputs& inputs, bool intermediates = true);
    // How many times each sequence was recorded (tests: replay, not re-record).
    int recordings() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

class CpuFramePipeline {
public:
    explicit CpuFramePipeline(const FrameConfig& config);
    const FrameConfig& config() const { return config_; }
    FrameResults run(const FrameInputs& inputs, bool intermediates = true) const;

private:
    FrameConfig config_;
};

}  // namespace offnet
OFFNET_PUBLIC_END
