#include "host/ops/gpu_ops.hpp"
#include "params/chw_to_tokens.h"

namespace offnet::gpu {

void chw_to_tokens(vk::CommandSequence& seq, const GpuTensor& x, int channels, int channels_out, const GpuTensor& y) {
    require(channels >= 1 && channels_out >= channels, "chw_to_tokens: channels_out must be >= channels");
    const int64_t pixels = x.numel() / channels;
    require(pixels * channels == x.numel(), "chw_to_tokens: input size is not a multiple of the channel count");
    require(y.numel() == pixels * channels_out, "chw_to_tokens: output must be [H*W, channels_out]");
    params::ChwToTokensParams p{static_cast<uint32_t>(channels), static_cast<uint32_t>(channels_out),
                                static_cast<uint32_t>(pixels), 0};
    vk::PipelineDesc desc{"chw_to_tokens",
                          std::vector<VkDescriptorType>(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                          sizeof(p),
                          {}};
    Grid g = grid_for(static_cast<uint64_t>(y.numel()), 128);
    seq.dispatch(desc, {x.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
