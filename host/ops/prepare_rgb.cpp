#include <algorithm>
#include <cmath>

#include "host/ops/opencv_linear_taps.hpp"
#include "host/ops/sensor_ops.hpp"
#include "params/prepare_rgb.h"

namespace offnet::gpu {

// OpenCV 4.x imgproc/resize.cpp, INTER_LINEAR, fixed point for 8-bit (INTER_RESIZE_COEF_BITS =
// 11): per axis fx = (float)((d + 0.5) * scale - 0.5) with scale = 1 / (dst / src) in double,
// s = floor(fx), fx -= s; weights saturate_cast<short>((1 - fx) * 2048) and (fx * 2048) (round
// half to even). Columns: s < 0 -> s = 0, fx = 0; s >= src - 1 -> s = src - 1, fx = 0 (OpenCV
// then uses S[s] * 2048 alone, the same as weights (2048, 0) on (s, s)). Rows: the weights keep
// fx; the row indices s and s + 1 are clamped to the image.
std::vector<int32_t> opencv_linear_table(int in_w, int in_h, int out_w, int out_h) {
    require(in_w > 0 && in_h > 0 && out_w > 0 && out_h > 0, "opencv_linear_table: sizes must be positive");
    std::vector<int32_t> t;
    t.reserve(4 * static_cast<size_t>(out_w + out_h));
    auto weight = [](float f) { return static_cast<int32_t>(std::nearbyint(f * 2048.0f)); };
    for (const LinearTap& c : opencv_linear_taps(in_w, out_w, true))
        t.insert(t.end(), {c.s0, c.s1, weight(c.w0), weight(c.w1)});
    for (const LinearTap& r : opencv_linear_taps(in_h, out_h, false))
        t.insert(t.end(), {r.s0, r.s1, weight(r.w0), weight(r.w1)});
    return t;
}

RgbSource rgb_source(Gpu& gpu, int in_w, int in_h, int out_w, int out_h, bool bgr, const std::string& name) {
    require(in_w > 0 && in_h > 0 && out_w > 0 && out_h > 0, "rgb_source '" + name + "': sizes must be positive");
    RgbSource s;
    s.in_w = in_w, s.in_h = in_h, s.out_w = out_w, s.out_h = out_h, s.bgr = bgr;
    const VkDeviceSize bytes = (VkDeviceSize(in_w) * in_h * 3 + 3) / 4 * 4;
    s.bytes = std::make_shared<vk::Buffer>(gpu.ctx, bytes, name + ".bytes");
    const std::vector<int32_t> table = opencv_linear_table(in_w, in_h, out_w, out_h);
    s.table = std::make_shared<vk::Buffer>(gpu.ctx, table.size() * sizeof(int32_t), name + ".table");
    s.table->upload(table.data(), table.size() * sizeof(int32_t));
    return s;
}

void upload_rgb(const uint8_t* hwc, size_t bytes, RgbSource& dst) {
    require(bytes == static_cast<size_t>(dst.in_w) * dst.in_h * 3,
            "upload_rgb: " + std::to_string(bytes) + " bytes for a " + std::to_string(dst.in_w) + "x" +
                std::to_string(dst.in_h) + " 3-channel image");
    dst.bytes->upload(hwc, bytes);
}

void prepare_rgb(vk::CommandSequence& seq, const RgbSource& src, const GpuTensor& rgb) {
    require(rgb.numel() == int64_t(3) * src.out_w * src.out_h, "prepare_rgb: output " + shape_to_string(rgb.shape) +
                                                                   " does not hold 3 x " + std::to_string(src.out_h) +
                                                                   " x " + std::to_string(src.out_w) + " values");
    params::PrepareRgbParams p{static_cast<uint32_t>(src.in_w),
                               static_cast<uint32_t>(src.in_h),
                               static_cast<uint32_t>(src.out_w),
                               static_cast<uint32_t>(src.out_h),
                               src.bgr ? PREPARE_RGB_BGR : 0u,
                               0u,
                               0u,
                               0u};
    const vk::PipelineDesc desc{division_variant(seq, "prepare_rgb"),
                                {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                 VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                sizeof(p),
                                {}};
    Grid g = grid_for(static_cast<uint64_t>(rgb.numel()), 128);
    seq.dispatch(desc, {{src.bytes.get(), vk::Access::Read}, vk::uint_texels(*src.table), rgb.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
