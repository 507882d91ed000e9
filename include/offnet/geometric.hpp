// Geometric freespace (no trained weights): ground plane from the dense depth by RANSAC, then
// traversable = valid depth AND SNE normal close to the plane normal AND point close to the plane
// AND 4-connected to the region in front of the vehicle. A baseline to run the whole pipeline
// (inputs, outputs, evaluation) without a checkpoint; it is not OFF-Net.
#pragma once
#include <cstdint>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// More RANSAC iterations than this take minutes a frame and gain nothing over a few hundred.
constexpr int kMaxRansacIterations = 1000000;

struct GeometricParams {
    float max_angle_deg = 20.0f;       // SNE normal vs plane normal
    float max_height_m = 0.25f;        // |signed distance of the point to the plane|
    int ransac_iterations = 200;       // 1..kMaxRansacIterations
    float inlier_dist_m = 0.1f;        // RANSAC inlier band (point-plane distance)
    int sample_stride = 4;             // RANSAC uses every stride-th pixel in u and v
    float max_range_m = 40.0f;         // RANSAC ignores points farther (dense depth is coarse there)
    float min_ground_row_frac = 0.4f;  // RANSAC uses rows v >= frac * H (the ground is below)
    // Plane prior: a candidate plane's normal must be within this angle of the camera's up
    // (0, -1, 0) (x right, y down, z forward), which rejects walls and tree lines.
    float max_plane_tilt_deg = 35.0f;
    uint32_t seed = 1;  // std::mt19937 seed: same input + seed -> same plane
    // Region in front of the vehicle: the bottom rows x centre columns, as fractions of H and W.
    // Candidate pixels there seed the 4-connected flood fill.
    float seed_height_frac = 0.2f;
    float seed_width_frac = 0.3f;
};

// n . p + d = 0 in the camera frame (metres), |n| = 1, n pointing up (n.y < 0).
struct GroundPlane {
    double n[3] = {0, -1, 0};
    double d = 0;
    size_t inliers = 0;  // of the least-squares refit
    bool found = false;  // false: no plane (too few valid points); then nothing is traversable
};

struct GeometricResult {
    int width = 0, height = 0;
    std::vector<uint8_t> class_map;  // H x W, 1 = traversable
    // Soft score in [0, 1]: traversable pixels 0.5 + 0.5 * margin, candidate pixels (normal and
    // height within thresholds) not connected to the seed region 0.49 * margin, others 0, where
    // margin = min(1 - angle / max_angle, 1 - |height| / max_height). class_map == (score >= 0.5).
    std::vector<float> score;
    GroundPlane plane;
};

// depth_hw: H x W metres (0 = no data); normals: 3 x H x W (or 1 x 3 x H x W) SNE normals of that
// depth (sne_normals_ref); intr: the camera's intrinsics at the depth's resolution (true cy, no
// SNE "-8" shift). Errors: shapes that disagree, non-finite or negative depth, bad params.
GeometricResult geometric_freespace(const Tensor& depth_hw, const Tensor& normals, CameraIntrinsics intr,
                                    const GeometricParams& params = {});

// RANSAC + least-squares refit only (exposed for tests and diagnostics).
GroundPlane fit_ground_plane(const Tensor& depth_hw, CameraIntrinsics intr, const GeometricParams& params = {});

// Adapter to the model's scoring path: the full-resolution class map resized to the network's
// output size w4 x h4 (e.g. 320 x 176) with INTER_NEAREST, so score_frame(..., Official) scores it
// exactly as it scores a network prediction. (For Protocol::Full the full-resolution class map can
// be passed to score_frame directly with w4 = W, h4 = H.)
std::vector<uint8_t> class_map_at(const std::vector<uint8_t>& class_map, int width, int height, int w4, int h4);

}  // namespace offnet
OFFNET_PUBLIC_END
