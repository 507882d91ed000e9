// GPU dispatchers of the sensor pipeline (spec sections 1, 3, 4), one per shader:
//   point_projection  shaders/point_projection.comp  vs reference/ops/point_projection.cpp
//   depth_rasterize   shaders/depth_rasterize.comp   vs rasterize_triangulation (depth_completion.cpp)
//   sne_normals       shaders/sne_normals.comp       vs reference/ops/sne_normals.cpp
//   prepare_rgb       shaders/prepare_rgb.comp       vs prepare_rgb (prepare_inputs.cpp)
//   resize_normals    shaders/resize_normals.comp    vs resize_normals (prepare_inputs.cpp)
// (The existing resize_bilinear op is not used for sn: it differs from cv::resize by up to 2.4e-4
// on normals maps, see shaders/resize_normals.comp.)
// Point and triangle counts live in a header of their buffers, not in push constants, so a
// sequence recorded once for a capacity replays for every scan / triangulation that fits.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "host/gpu_tensor.hpp"
#include "offnet/error.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet::gpu {

// The variant of a sensor shader whose result a division decides: `base`, or with
// KernelTuning::perturb = "division" its test twin `base`_sloppy_division, whose driver division
// is 2 ULP off (shaders/include/portable_math.glsl), to show the result does not depend on it.
inline std::string division_variant(const vk::CommandSequence& seq, const std::string& base) {
    return seq.tuning().perturb == "division" ? base + "_sloppy_division" : base;
}

// LiDAR points on the device: { uint n; 3 x pad; float xyz[3 * capacity] }.
struct PointBuffer {
    std::shared_ptr<vk::Buffer> buffer;
    uint32_t capacity = 0;
};
PointBuffer point_buffer(Gpu& gpu, uint32_t capacity, const std::string& name);
// Writes the count header and the xyz values; more points than the capacity is an Error.
void upload_points(const PointCloud& cloud, PointBuffer& dst);

// Records: clear `keys` (uint [H, W] scratch), project every point (nearest per pixel) and
// resolve into `sparse` ([H, W] float metres, 0 = no point). H, W come from params.
void point_projection(vk::CommandSequence& seq, const ProjectionParams& params, const PointBuffer& points,
                      const GpuTensor& keys, const GpuTensor& sparse);

// Triangles on the device: { uint n; 3 x pad; 9 words per triangle (a, b, c as int pixel
// positions, then their depths as float bits) }.
struct TriangleBuffer {
    std::shared_ptr<vk::Buffer> buffer;
    uint32_t capacity = 0;
};
TriangleBuffer triangle_buffer(Gpu& gpu, uint32_t capacity, const std::string& name);
void upload_triangles(const Triangulation& tri, TriangleBuffer& dst);

// Records: clear `owner` (uint [H, W] scratch), mark each pixel's smallest covering triangle,
// interpolate into `dense` ([H, W] metres, 0 outside the hull).
void depth_rasterize(vk::CommandSequence& seq, const TriangleBuffer& tris, const GpuTensor& owner,
                     const GpuTensor& dense);

// depth [H, W] -> normals [3, H, W] (or [1, 3, H, W]). shift_cy_by_8 and opts as in sne_normals_ref.
void sne_normals(vk::CommandSequence& seq, const GpuTensor& depth, CameraIntrinsics intr, bool shift_cy_by_8,
                 const GpuTensor& normals, SneOptions opts = {});

// An 8-bit 3-channel source image and OpenCV's INTER_LINEAR coefficient table for one
// (input size, output size) pair.
struct RgbSource {
    std::shared_ptr<vk::Buffer> bytes;  // HWC bytes, 4 per uint
    std::shared_ptr<vk::Buffer> table;  // params/prepare_rgb.h
    int in_w = 0, in_h = 0, out_w = 0, out_h = 0;
    bool bgr = false;  // bytes are B, G, R
};
RgbSource rgb_source(Gpu& gpu, int in_w, int in_h, int out_w, int out_h, bool bgr, const std::string& name);
void upload_rgb(const uint8_t* hwc, size_t bytes, RgbSource& dst);
// The table OpenCV 4.x cv::resize(INTER_LINEAR) builds for 8-bit images (exposed for tests).
std::vector<int32_t> opencv_linear_table(int in_w, int in_h, int out_w, int out_h);

// Records: resize + / 255 into `rgb` [1, 3, out_h, out_w] (RGB order).
void prepare_rgb(vk::CommandSequence& seq, const RgbSource& src, const GpuTensor& rgb);

// cv::resize(INTER_LINEAR) of float32 [C, H, W] maps (OpenCV's float path reproduced).
struct ResizeTable {
    std::shared_ptr<vk::Buffer> table;  // params/resize_normals.h
    int in_w = 0, in_h = 0, out_w = 0, out_h = 0;
};
std::vector<uint32_t> opencv_linear_table_f32(int in_w, int in_h, int out_w, int out_h);
ResizeTable resize_table(Gpu& gpu, int in_w, int in_h, int out_w, int out_h, const std::string& name);
// x [C, in_h, in_w] -> y [C, out_h, out_w] (or with a leading 1).
void resize_normals(vk::CommandSequence& seq, const GpuTensor& x, int channels, const ResizeTable& table,
                    const GpuTensor& y);

}  // namespace offnet::gpu
