#include "host/ops/gemm_vec4_dispatch.hpp"
#include "host/ops/gpu_ops.hpp"
#include "params/linear.h"
#include "reference/ops/ref_ops.hpp"

namespace offnet::gpu {

Tensor linear_weight_layout(const Tensor& w) {
    require(w.rank() == 2, "linear_weight_layout: weight must be [out, in], got " + w.shape_str());
    return ref::transpose2d(w);
}

void linear(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& wt, const GpuTensor* bias,
            const GpuTensor* residual, const GpuTensor& y, bool relu) {
    require(wt.shape.size() == 2,
            "linear: device weight must be [K, N] (transposed), got " + shape_to_string(wt.shape));
    const int64_t k = wt.shape[0], n = wt.shape[1];
    require(!x.shape.empty() && x.shape.back() == k,
            "linear: input " + shape_to_string(x.shape) + " does not end in K = " + std::to_string(k));
    const int64_t m = x.numel() / k;
    require(m >= 1 && n >= 1, "linear: empty input or output");
    require(y.numel() == m * n, "linear: output " + shape_to_string(y.shape) + " is not M x N = " + std::to_string(m) +
                                    " x " + std::to_string(n));
    require(!bias || bias->numel() == n, "linear: bias must have N = " + std::to_string(n) + " values");
    require(!residual || residual->numel() == m * n, "linear: residual must be M x N");
    params::LinearParams p{static_cast<uint32_t>(m), static_cast<uint32_t>(n), static_cast<uint32_t>(k), 0};
    if (bias) p.flags |= LINEAR_HAS_BIAS;
    if (residual) p.flags |= LINEAR_HAS_RESIDUAL;
    if (relu) p.flags |= LINEAR_RELU;
    // Absent bias/residual bind y's input again (read-only, never read by the shader).
    const GpuTensor& bias_or_x = bias ? *bias : x;
    const GpuTensor& res_or_x = residual ? *residual : x;
    if (k % 4 == 0 && n % 4 == 0) {
        params::GemmVec4Params g{};
        g.M = p.M;
        g.N = p.N;
        g.K = p.K;
        g.flags = p.flags;
        dispatch_gemm_vec4(seq, "gemm_vec4", g, {x, wt, bias, residual, nullptr, y});
        return;
    }
    vk::PipelineDesc desc{"linear", std::vector<VkDescriptorType>(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER), sizeof(p), {}};
    seq.dispatch(desc, {x.read(), wt.read(), bias_or_x.read(), res_or_x.read(), y.write()}, &p,
                 static_cast<uint32_t>((n + 63) / 64), static_cast<uint32_t>((m + 63) / 64));
}

}  // namespace offnet::gpu
