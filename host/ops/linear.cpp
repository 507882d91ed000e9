#include "host/ops/gpu_ops.hpp"
#include "params/linear.h"

namespace offnet::gpu {

void linear(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& wt, const GpuTensor* bias,
            const GpuTensor* residual, const GpuTensor& y, bool relu) {
    require(wt.shape.size() == 2, "linear: device weight must be [K, N] (transposed), got " + shape_to_string(wt.shape));
    const int64_t k = wt.shape[0], n = wt.shape[1];
    require(!x.shape.empty() && x.shape.back() == k,
            "linear: input " + shape_to_string(x.shape) + " does not end in K = " + std::to_string(k));
    const int64_t m = x.numel() / k;
    require(m >= 1 && n >= 1, "linear: empty input or output");
    require(y.numel() == m * n, "linear: output " + shape_to_string(y.shape) + " is not M x N = " +
                                    std::to_string(m) + " x " + std::to_string(n));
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
        const uint32_t rows = 8, col4 = 2;  // register block of Y per invocation (see linear_vec4.comp)
        vk::PipelineDesc desc{"linear_vec4",
                              {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                               VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                               VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                              sizeof(p),
                              {rows, col4}};
        const uint64_t blocks = uint64_t((n / 4 + col4 - 1) / col4) * uint64_t((m + rows - 1) / rows);
        Grid g = grid_for(blocks, 64);
        seq.dispatch(desc, {x.read(), wt.read(), bias_or_x.read(), res_or_x.read(), y.write()}, &p, g.x, g.y);
        return;
    }
    vk::PipelineDesc desc{"linear", std::vector<VkDescriptorType>(5, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER), sizeof(p), {}};
    seq.dispatch(desc, {x.read(), wt.read(), bias_or_x.read(), res_or_x.read(), y.write()}, &p,
                 static_cast<uint32_t>((n + 63) / 64), static_cast<uint32_t>((m + 63) / 64));
}

}  // namespace offnet::gpu
