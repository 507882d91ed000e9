// conv2d as an implicit GEMM (shaders/gemm_vec4.comp, variant conv2d_vec4): token-layout input
// and output, groups = 1, Cin and Cout multiples of 4. The weight must be in GEMM layout
// [(ky, kx, ci), Cout] (ref::conv_weight_to_gemm), uploaded once.
#include "host/ops/gemm_vec4_dispatch.hpp"
#include "host/ops/gpu_ops.hpp"
#include "params/linear.h"

namespace offnet::gpu {

bool conv2d_gemm_supported(const Conv2dShape& s) {
    return s.groups == 1 && s.cin % 4 == 0 && s.cout % 4 == 0 && s.input_hwc && s.output_hwc && !s.gelu &&
           s.stride_y == s.stride_x && s.pad_y == s.pad_x;
}

void conv2d_gemm(vk::CommandSequence& seq, const Conv2dShape& s, const GpuTensor& x, const GpuTensor& w_gemm,
                 const GpuTensor& bias, const GpuTensor& y) {
    require(conv2d_gemm_supported(s), "conv2d_gemm: needs token layout in and out, groups 1, Cin and Cout % 4 == 0, "
                                      "equal strides and paddings, no GELU");
    require(s.out_h() >= 1 && s.out_w() >= 1, "conv2d_gemm: input smaller than the kernel");
    const int64_t k = int64_t(s.kernel_h) * s.kernel_w * s.cin;
    require(w_gemm.shape == std::vector<int64_t>{k, s.cout},
            "conv2d_gemm: weight must be in GEMM layout [KH*KW*Cin, Cout] = [" + std::to_string(k) + ", " +
                std::to_string(s.cout) + "], got " + shape_to_string(w_gemm.shape));
    require(x.numel() == int64_t(s.in_h) * s.in_w * s.cin, "conv2d_gemm: input does not hold H*W*Cin values");
    require(bias.numel() == s.cout, "conv2d_gemm: bias must have Cout values");
    const int64_t m = int64_t(s.out_h()) * s.out_w();
    require(y.numel() == m * s.cout, "conv2d_gemm: output does not hold OH*OW*Cout values");
    params::GemmVec4Params p{};
    p.M = static_cast<uint32_t>(m);
    p.N = static_cast<uint32_t>(s.cout);
    p.K = static_cast<uint32_t>(k);
    p.flags = LINEAR_HAS_BIAS;
    p.in_h = s.in_h;
    p.in_w = s.in_w;
    p.cin = s.cin;
    p.out_w = s.out_w();
    p.kernel_h = s.kernel_h;
    p.kernel_w = s.kernel_w;
    p.stride = s.stride_y;
    p.pad = s.pad_y;
    dispatch_gemm_vec4(seq, "conv2d_vec4", p, x, w_gemm, bias, x, y);
}

}  // namespace offnet::gpu
