#include "host/ops/gpu_ops.hpp"
#include "params/layernorm.h"

namespace offnet::gpu {

void layernorm(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& gamma, const GpuTensor& beta, float eps,
               const GpuTensor& y) {
    require(!x.shape.empty(), "layernorm: input has no dimensions");
    const int64_t c = x.shape.back();
    require(c > 0 && gamma.numel() == c && beta.numel() == c,
            "layernorm: gamma and beta must have " + std::to_string(c) + " values");
    require(y.numel() == x.numel(), "layernorm: output size differs from input");
    params::LayerNormParams p{static_cast<uint32_t>(x.numel() / c), static_cast<uint32_t>(c), eps, 0};
    // C % 4 == 0 (every layernorm of the network): vec4 texel reads, the fast path on lavapipe.
    const bool vec4 = c % 4 == 0;
    std::vector<VkDescriptorType> types(4, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
    if (vec4)
        types = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                 VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    const vk::PipelineDesc desc =
        vec4 ? output_pipeline("layernorm_vec4", y, types, sizeof(p)) : vk::PipelineDesc{"layernorm", types, sizeof(p)};
    Grid g = grid_for(p.rows, 64);
    seq.dispatch(desc, {x.read(), gamma.read(), beta.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
