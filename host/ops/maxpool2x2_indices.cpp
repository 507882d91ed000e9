#include "host/ops/gpu_ops.hpp"
#include "params/maxpool2x2_indices.h"

namespace offnet::gpu {

void maxpool2x2_indices(vk::CommandSequence& seq, const GpuTensor& x, int channels, int in_h, int in_w,
                        const GpuTensor& y, const GpuTensor& offsets) {
    require(channels % 4 == 0, "maxpool2x2_indices: channels must be a multiple of 4");
    require(in_h >= 2 && in_w >= 2, "maxpool2x2_indices: input smaller than the 2x2 window");
    require(!x.half() && !y.half(), "maxpool2x2_indices: float32 storage only");
    require(x.numel() == int64_t(in_h) * in_w * channels, "maxpool2x2_indices: input must be [H*W, C]");
    const int64_t out_px = int64_t(in_h / 2) * (in_w / 2);
    require(y.numel() == out_px * channels, "maxpool2x2_indices: output must be [(H/2)*(W/2), C]");
    require(offsets.numel() == out_px * channels / 4,
            "maxpool2x2_indices: offsets must hold one uint per output texel");
    const auto& lim = seq.context().properties().limits;
    require(uint64_t(y.bytes()) <= lim.maxStorageBufferRange, "maxpool2x2_indices: output exceeds one storage binding");
    params::MaxPool2x2IndicesParams p{};
    p.channels4 = static_cast<uint32_t>(channels / 4);
    p.in_h = in_h;
    p.in_w = in_w;
    p.out_h = in_h / 2;
    p.out_w = in_w / 2;
    vk::PipelineDesc desc{"maxpool2x2_indices",
                          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                          sizeof(p),
                          {}};
    const Grid g = grid_for(uint64_t(out_px) * p.channels4, 64);
    seq.dispatch(desc, {x.read(), y.write(), offsets.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
