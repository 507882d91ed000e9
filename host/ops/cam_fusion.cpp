#include "host/ops/gpu_ops.hpp"
#include "params/cam_fusion.h"

namespace offnet::gpu {

void cam_fusion(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& y, const GpuTensor& f,
                const GpuTensor& c1, const GpuTensor& s) {
    const int64_t n = x.numel();
    require(y.numel() == n && f.numel() == n && c1.numel() == n && s.numel() == n,
            "cam_fusion: x, y, fc(x+y), c1 and the sum must all have the same size");
    params::CamFusionParams p{static_cast<uint32_t>(n), 0, 0, 0};
    vk::PipelineDesc desc{"cam_fusion",
                          std::vector<VkDescriptorType>(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                          sizeof(p),
                          {}};
    Grid g = grid_for(static_cast<uint64_t>(n), 128);
    seq.dispatch(desc, {x.read(), y.read(), f.read(), c1.write(), s.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
