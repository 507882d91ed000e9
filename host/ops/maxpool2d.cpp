#include "host/ops/gpu_ops.hpp"
#include "params/maxpool2d.h"

namespace offnet::gpu {

void maxpool2d(vk::CommandSequence& seq, const MaxPoolShape& s, const GpuTensor& x, const GpuTensor& y) {
    const int in_stride = s.in_stride ? s.in_stride : s.channels;
    require(s.channels % 4 == 0 && in_stride % 4 == 0 && s.in_offset % 4 == 0,
            "maxpool2d: channels, channel stride and offset must be multiples of 4");
    require(s.in_offset + s.channels <= in_stride, "maxpool2d: channels overrun the input's channel stride");
    require(s.kernel >= 1 && s.stride >= 1 && s.pad >= 0 && 2 * s.pad <= s.kernel,
            "maxpool2d: padding must be at most half the kernel (PyTorch's rule)");
    require(s.out_h() >= 1 && s.out_w() >= 1, "maxpool2d: input smaller than the kernel");
    require(x.numel() == int64_t(s.in_h) * s.in_w * in_stride,
            "maxpool2d: input " + shape_to_string(x.shape) + " does not hold H*W pixels of the channel stride");
    const int64_t out_pixels = int64_t(s.out_h()) * s.out_w();
    require(y.numel() == out_pixels * s.channels, "maxpool2d: output must be [OH*OW, C]");
    require(uint64_t(y.bytes()) <= seq.context().properties().limits.maxStorageBufferRange,
            "maxpool2d: output " + shape_to_string(y.shape) + " exceeds one storage binding");
    params::MaxPool2dParams p{};
    p.channels4 = static_cast<uint32_t>(s.channels / 4);
    p.in_h = s.in_h;
    p.in_w = s.in_w;
    p.out_h = s.out_h();
    p.out_w = s.out_w();
    p.kernel = s.kernel;
    p.stride = s.stride;
    p.pad = s.pad;
    p.in_stride4 = in_stride / 4;
    p.in_offset4 = s.in_offset / 4;
    const vk::PipelineDesc desc =
        output_pipeline("maxpool2d", y, {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        sizeof(p));
    const Grid g = grid_for(uint64_t(out_pixels) * p.channels4, 64);
    seq.dispatch(desc, {x.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
