#include "host/ops/gpu_ops.hpp"
#include "params/resize_bilinear.h"

namespace offnet::gpu {

void resize_bilinear(vk::CommandSequence& seq, const ResizeShape& shape, const GpuTensor& x, const GpuTensor& y) {
    const int channels = shape.channels, in_h = shape.in_h, in_w = shape.in_w, out_h = shape.out_h, out_w = shape.out_w;
    const bool hwc = shape.hwc, accumulate = shape.accumulate, relu = shape.relu;
    require(channels > 0 && in_h > 0 && in_w > 0 && out_h > 0 && out_w > 0, "resize_bilinear: empty size");
    require(x.numel() == int64_t(channels) * in_h * in_w,
            "resize_bilinear: input " + shape_to_string(x.shape) + " does not hold C x H x W values");
    require(y.numel() == int64_t(channels) * out_h * out_w,
            "resize_bilinear: output " + shape_to_string(y.shape) + " does not hold C x OH x OW values");
    params::ResizeBilinearParams p{static_cast<uint32_t>(channels),
                                   static_cast<uint32_t>(in_h),
                                   static_cast<uint32_t>(in_w),
                                   static_cast<uint32_t>(out_h),
                                   static_cast<uint32_t>(out_w),
                                   0u,
                                   0u,
                                   0u};
    p.flags = (hwc ? RESIZE_HWC : 0u) | (accumulate ? RESIZE_ACCUMULATE : 0u) | (relu ? RESIZE_RELU : 0u);
    if (hwc && channels % 4 == 0) {
        vk::PipelineDesc desc{"resize_bilinear_vec4",
                              {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                              sizeof(p),
                              {}};
        Grid g = grid_for(static_cast<uint64_t>(y.numel() / 4), 64);
        seq.dispatch(desc, {x.read(), accumulate ? y.read_write() : y.write()}, &p, g.x, g.y);
        return;
    }
    vk::PipelineDesc desc{"resize_bilinear",
                          std::vector<VkDescriptorType>(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                          sizeof(p),
                          {}};
    Grid g = grid_for(static_cast<uint64_t>(y.numel()), 128);
    seq.dispatch(desc, {x.read(), accumulate ? y.read_write() : y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
