// conv2d as an implicit GEMM (shaders/gemm_vec4.comp, variants conv2d_vec4, _up2 and _unpool2):
// token-layout input and output, groups = 1, Cin and Cout multiples of 4. The weight must be in
// GEMM layout [(ky, kx, ci), Cout] (conv2d_gemm_weight_layout), uploaded once.
#include <cmath>

#include "host/ops/gemm_vec4_dispatch.hpp"
#include "host/ops/gpu_ops.hpp"
#include "params/linear.h"

namespace offnet::gpu {

Tensor conv2d_gemm_weight_layout(const Tensor& w) {
    require(w.rank() == 4, "conv2d_gemm_weight_layout: weight must be [Cout, Cin, KH, KW], got " + w.shape_str());
    const int64_t co = w.shape[0], ci = w.shape[1], kh = w.shape[2], kw = w.shape[3];
    Tensor g({kh * kw * ci, co});
    for (int64_t o = 0; o < co; ++o)
        for (int64_t c = 0; c < ci; ++c)
            for (int64_t y = 0; y < kh; ++y)
                for (int64_t x = 0; x < kw; ++x)
                    g.data[((y * kw + x) * ci + c) * co + o] = w.data[((o * ci + c) * kh + y) * kw + x];
    return g;
}

ConvStrides conv_view_strides(const std::string& op, const Conv2dShape& s, const ConvViews& v) {
    const int in_stride = v.in_stride ? v.in_stride : s.cin, out_stride = v.out_stride ? v.out_stride : s.cout;
    require(in_stride % 4 == 0 && v.in_offset % 4 == 0 && out_stride % 4 == 0 && v.out_offset % 4 == 0,
            op + ": channel strides and offsets must be multiples of 4");
    require(v.in_offset + s.cin <= in_stride, op + ": input channels overrun the input's channel stride");
    require(v.out_offset + s.cout <= out_stride, op + ": output channels overrun the output's channel stride");
    return {in_stride, out_stride};
}

bool conv2d_gemm_supported(const Conv2dShape& s) {
    return s.groups == 1 && s.cin % 4 == 0 && s.cout % 4 == 0 && s.input_hwc && s.output_hwc && !s.gelu &&
           s.stride_y == s.stride_x && s.pad_y == s.pad_x;
}

namespace {

enum class InputTransform { None, Upsample2, Unpool2 };

// `conv_h` x `conv_w`: the size the conv sees; s.in_h x s.in_w the stored input's.
void dispatch_conv(vk::CommandSequence& seq, const std::string& op, const Conv2dShape& s, int conv_h, int conv_w,
                   InputTransform transform, const GpuTensor& x, const GpuTensor* offsets, const GpuTensor& w_gemm,
                   const GpuTensor& bias, const GpuTensor& y, const ConvViews& v, const ConvEpilogue& e) {
    require(conv2d_gemm_supported(s), op + ": needs token layout in and out, groups 1, Cin and Cout % 4 == 0, "
                                           "equal strides and paddings, no GELU");
    Conv2dShape seen = s;
    seen.in_h = conv_h;
    seen.in_w = conv_w;
    require(seen.out_h() >= 1 && seen.out_w() >= 1, op + ": input smaller than the kernel");
    const int64_t k = int64_t(s.kernel_h) * s.kernel_w * s.cin;
    require(w_gemm.shape == std::vector<int64_t>{k, s.cout},
            op + ": weight must be in GEMM layout [KH*KW*Cin, Cout] = [" + std::to_string(k) + ", " +
                std::to_string(s.cout) + "], got " + shape_to_string(w_gemm.shape));
    const auto [in_stride, out_stride] = conv_view_strides(op, s, v);
    require(x.numel() == int64_t(s.in_h) * s.in_w * in_stride,
            op + ": input " + shape_to_string(x.shape) + " does not hold " + std::to_string(s.in_h) + "x" +
                std::to_string(s.in_w) + " pixels of " + std::to_string(in_stride) + " channels");
    require(bias.numel() == s.cout, op + ": bias must have Cout values");
    const int64_t m = int64_t(seen.out_h()) * seen.out_w();
    require(y.numel() == m * out_stride, op + ": output " + shape_to_string(y.shape) + " does not hold " +
                                             std::to_string(m) + " pixels of " + std::to_string(out_stride) +
                                             " channels");
    for (const GpuTensor* t : {e.residual, e.post_add})
        require(!t || t->numel() == m * s.cout, op + ": residual / post-add must be OH*OW x Cout, dense");
    params::GemmVec4Params p{};
    p.M = static_cast<uint32_t>(m);
    p.N = static_cast<uint32_t>(s.cout);
    p.K = static_cast<uint32_t>(k);
    require(!e.post_mean || e.post_add, op + ": a mean fusion needs the other stream (post_add)");
    p.flags = (e.relu ? LINEAR_RELU : 0u) | (e.post_mean ? LINEAR_POST_HALF : 0u);
    p.in_h = conv_h;
    p.in_w = conv_w;
    p.cin = s.cin;
    p.out_w = seen.out_w();
    p.kernel_h = s.kernel_h;
    p.kernel_w = s.kernel_w;
    p.stride = s.stride_y;
    p.pad = s.pad_y;
    p.a_stride4 = in_stride / 4;
    p.a_offset4 = v.in_offset / 4;
    p.y_stride4 = out_stride / 4;
    p.y_offset4 = v.out_offset / 4;
    p.src_h = s.in_h;
    p.src_w = s.in_w;
    // PyTorch's align_corners ratio, as it computes it: float32 (n - 1) / (2n - 1); 0 for n = 1.
    p.ratio_y = conv_h > 1 ? float(s.in_h - 1) / float(conv_h - 1) : 0.0f;
    p.ratio_x = conv_w > 1 ? float(s.in_w - 1) / float(conv_w - 1) : 0.0f;
    if (transform == InputTransform::Unpool2) {
        require(offsets && offsets->numel() == int64_t(s.in_h) * s.in_w * s.cin / 4,
                op + ": unpool offsets must hold one uint per pooled texel ([pooled H*W, Cin/4])");
        require((conv_h == 2 * s.in_h || conv_h == 2 * s.in_h + 1) &&
                    (conv_w == 2 * s.in_w || conv_w == 2 * s.in_w + 1),
                op + ": the unpooled size must be twice the pooled size (or one more: unpool5's output_size)");
    }
    const char* variant = transform == InputTransform::None        ? "conv2d_vec4"
                          : transform == InputTransform::Upsample2 ? "conv2d_vec4_up2"
                                                                   : "conv2d_vec4_unpool2";
    dispatch_gemm_vec4(seq, variant, p, {x, w_gemm, &bias, e.residual, e.post_add, y, offsets});
}

}  // namespace

void conv2d_gemm(vk::CommandSequence& seq, const Conv2dShape& s, const GpuTensor& x, const GpuTensor& w_gemm,
                 const GpuTensor& bias, const GpuTensor& y, const ConvViews& views, const ConvEpilogue& epilogue) {
    dispatch_conv(seq, "conv2d_gemm", s, s.in_h, s.in_w, InputTransform::None, x, nullptr, w_gemm, bias, y, views,
                  epilogue);
}

void conv2d_upsample2(vk::CommandSequence& seq, const Conv2dShape& s, const GpuTensor& x, const GpuTensor& w_gemm,
                      const GpuTensor& bias, const GpuTensor& y, const ConvViews& views, const ConvEpilogue& epilogue) {
    dispatch_conv(seq, "conv2d_upsample2", s, 2 * s.in_h, 2 * s.in_w, InputTransform::Upsample2, x, nullptr, w_gemm,
                  bias, y, views, epilogue);
}

void conv2d_unpool2(vk::CommandSequence& seq, const Conv2dShape& s, int pooled_h, int pooled_w, const GpuTensor& x,
                    const GpuTensor& offsets, const GpuTensor& w_gemm, const GpuTensor& bias, const GpuTensor& y,
                    const ConvViews& views, const ConvEpilogue& epilogue) {
    Conv2dShape stored = s;
    stored.in_h = pooled_h;
    stored.in_w = pooled_w;
    dispatch_conv(seq, "conv2d_unpool2", stored, s.in_h, s.in_w, InputTransform::Unpool2, x, &offsets, w_gemm, bias, y,
                  views, epilogue);
}

}  // namespace offnet::gpu
