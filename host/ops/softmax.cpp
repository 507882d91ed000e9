#include "host/ops/gpu_ops.hpp"
#include "params/softmax.h"

namespace offnet::gpu {

void softmax(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& y) {
    require(!x.shape.empty() && x.shape.back() > 0, "softmax: input needs a non-empty last dimension");
    require(y.numel() == x.numel(), "softmax: output size differs from input");
    const int64_t c = x.shape.back();
    params::SoftmaxParams p{static_cast<uint32_t>(x.numel() / c), static_cast<uint32_t>(c), 0, 0};
    vk::PipelineDesc desc{"softmax",
                          std::vector<VkDescriptorType>(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                          sizeof(p),
                          {}};
    Grid g = grid_for(p.rows, 64);
    seq.dispatch(desc, {x.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
