#include <algorithm>
#include "host/ops/gpu_ops.hpp"

#include "params/elementwise.h"

namespace offnet::gpu {

void elementwise(vk::CommandSequence& seq, Elementwise op, const GpuTensor& a, const GpuTensor* b, const GpuTensor& y) {
    const bool binary = op == Elementwise::Add || op == Elementwise::Mul;
    require(!binary || b, "elementwise: binary op needs a second input");
    if (b)
        require(b->numel() == a.numel(), "elementwise: inputs differ in size (" + shape_to_string(a.shape) + " vs " +
                                             shape_to_string(b->shape) + ")");
    require(y.numel() == a.numel(), "elementwise: output size differs from input");
    vk::PipelineDesc desc{"elementwise",
                          std::vector<VkDescriptorType>(3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                          sizeof(params::ElementwiseParams),
                          {static_cast<uint32_t>(op)}};
    // Chunks that fit one storage-buffer binding (maxStorageBufferRange is 128 MiB on lavapipe),
    // aligned to the device's binding-offset alignment.
    const auto& lim = seq.context().properties().limits;
    const uint64_t align = std::max<uint64_t>(lim.minStorageBufferOffsetAlignment, 4);
    uint64_t chunk_bytes = (static_cast<uint64_t>(lim.maxStorageBufferRange) / align) * align;
    chunk_bytes = std::min<uint64_t>(chunk_bytes, 1ull << 30);
    const uint64_t chunk = chunk_bytes / sizeof(float);
    const uint64_t total = static_cast<uint64_t>(a.numel());
    for (uint64_t start = 0; start < total || (total == 0 && start == 0); start += chunk) {
        uint64_t count = std::min<uint64_t>(chunk, total - start);
        if (count == 0) break;
        VkDeviceSize off = start * sizeof(float), range = count * sizeof(float);
        params::ElementwiseParams p{static_cast<uint32_t>(count), 0, 0, 0};
        Grid g = grid_for(count, 128);
        const GpuTensor& bb = b ? *b : a;
        seq.dispatch(desc,
                     {a.ref(vk::Access::Read, off, range), bb.ref(vk::Access::Read, off, range),
                      y.ref(vk::Access::Write, off, range)},
                     &p, g.x, g.y);
    }
}

}  // namespace offnet::gpu
