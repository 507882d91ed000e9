#include "host/ops/gpu_ops.hpp"
#include "params/linear.h"

namespace offnet::gpu {

void linear(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& w, const GpuTensor* bias,
            const GpuTensor* residual, const GpuTensor& y, bool relu) {
    require(w.shape.size() == 2, "linear: weight must be [N, K], got " + shape_to_string(w.shape));
    const int64_t n = w.shape[0], k = w.shape[1];
    require(!x.shape.empty() && x.shape.back() == k,
            "linear: input " + shape_to_string(x.shape) + " does not end in K = " + std::to_string(k));
    const int64_t m = x.numel() / k;
    require(y.numel() == m * n, "linear: output " + shape_to_string(y.shape) + " is not M x N = " +
                                    std::to_string(m) + " x " + std::to_string(n));
    require(!bias || bias->numel() == n, "linear: bias must have N = " + std::to_string(n) + " values");
    require(!residual || residual->numel() == m * n, "linear: residual must be M x N");
    params::LinearParams p{static_cast<uint32_t>(m), static_cast<uint32_t>(n), static_cast<uint32_t>(k), 0};
    if (bias) p.flags |= LINEAR_HAS_BIAS;
    if (residual) p.flags |= LINEAR_HAS_RESIDUAL;
    if (relu) p.flags |= LINEAR_RELU;
    vk::PipelineDesc desc{"linear", std::vector<VkDescriptorType>(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER), sizeof(p), {}};
    // Absent bias/residual bind x again (read-only, never read by the shader).
    seq.dispatch(desc, {x.read(), w.read(), (bias ? *bias : x).read(), (residual ? *residual : x).read(), y.write()},
                 &p, static_cast<uint32_t>((n + 63) / 64), static_cast<uint32_t>((m + 63) / 64));
}

}  // namespace offnet::gpu
