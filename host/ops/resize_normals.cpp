#include <algorithm>
#include <cmath>
#include <cstring>

#include "host/ops/opencv_linear_taps.hpp"
#include "host/ops/sensor_ops.hpp"
#include "params/resize_normals.h"

namespace offnet::gpu {

// OpenCV 4.x imgproc/resize.cpp, INTER_LINEAR, float path: the taps of opencv_linear_taps with
// weights 1 - f and f kept as float32.
std::vector<uint32_t> opencv_linear_table_f32(int in_w, int in_h, int out_w, int out_h) {
    require(in_w > 0 && in_h > 0 && out_w > 0 && out_h > 0, "opencv_linear_table_f32: sizes must be positive");
    std::vector<uint32_t> t;
    t.reserve(4 * static_cast<size_t>(out_w + out_h));
    auto bits = [](float f) {
        uint32_t u;
        std::memcpy(&u, &f, 4);
        return u;
    };
    for (const LinearTap& c : opencv_linear_taps(in_w, out_w, true))
        t.insert(t.end(), {uint32_t(c.s0), uint32_t(c.s1), bits(c.w0), bits(c.w1)});
    for (const LinearTap& r : opencv_linear_taps(in_h, out_h, false))
        t.insert(t.end(), {uint32_t(r.s0), uint32_t(r.s1), bits(r.w0), bits(r.w1)});
    return t;
}

ResizeTable resize_table(Gpu& gpu, int in_w, int in_h, int out_w, int out_h, const std::string& name) {
    ResizeTable r;
    r.in_w = in_w, r.in_h = in_h, r.out_w = out_w, r.out_h = out_h;
    const std::vector<uint32_t> t = opencv_linear_table_f32(in_w, in_h, out_w, out_h);
    r.table = std::make_shared<vk::Buffer>(gpu.ctx, t.size() * sizeof(uint32_t), name);
    r.table->upload(t.data(), t.size() * sizeof(uint32_t));
    return r;
}

void resize_normals(vk::CommandSequence& seq, const GpuTensor& x, int channels, const ResizeTable& table,
                    const GpuTensor& y) {
    require(channels > 0 && x.numel() == int64_t(channels) * table.in_w * table.in_h,
            "resize_normals: input " + shape_to_string(x.shape) + " does not hold " + std::to_string(channels) + " x " +
                std::to_string(table.in_h) + " x " + std::to_string(table.in_w) + " values");
    require(y.numel() == int64_t(channels) * table.out_w * table.out_h,
            "resize_normals: output " + shape_to_string(y.shape) + " does not hold " + std::to_string(channels) +
                " x " + std::to_string(table.out_h) + " x " + std::to_string(table.out_w) + " values");
    require(table.out_w % 4 == 0, "resize_normals: output width " + std::to_string(table.out_w) +
                                      " is not a multiple of 4 (the shader stores 4 columns at a time)");
    params::ResizeNormalsParams p{static_cast<uint32_t>(channels),
                                  static_cast<uint32_t>(table.in_w),
                                  static_cast<uint32_t>(table.in_h),
                                  static_cast<uint32_t>(table.out_w),
                                  static_cast<uint32_t>(table.out_h),
                                  0u,
                                  0u,
                                  0u};
    const vk::PipelineDesc desc{"resize_normals",
                                {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                 VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                sizeof(p),
                                {}};
    Grid g = grid_for(static_cast<uint64_t>(y.numel()) / 4, 128);
    seq.dispatch(desc, {x.read(), vk::uint_texels(*table.table), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
