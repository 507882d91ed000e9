// CPU reference ops (Eigen / plain loops, float32), PyTorch semantics. One op per source file
// (reference/ops/<op>.cpp), mirrored by shaders/<op>.comp and host/ops/<op>.cpp.
#pragma once
#include <utility>
#include <vector>

#include "offnet/tensor.hpp"

namespace offnet::ref {

// y[M,N] = x[M,K] w[N,K]^T (+ bias[N]) (+ residual[M,N]) (ReLU if relu); y keeps x's leading dims.
Tensor linear(const Tensor& x, const Tensor& w, const Tensor* bias, const Tensor* residual = nullptr,
              bool relu = false);
// Layernorm over the last dimension.
Tensor layernorm(const Tensor& x, const Tensor& gamma, const Tensor& beta, float eps);
Tensor add(const Tensor& a, const Tensor& b);
Tensor mul(const Tensor& a, const Tensor& b);
Tensor sigmoid(const Tensor& a);
Tensor gelu(const Tensor& a);  // exact erf form
Tensor relu(const Tensor& a);
// Softmax over the last dimension.
Tensor softmax(const Tensor& x);

struct Conv2dOptions {
    int stride_y = 1, stride_x = 1, pad_y = 0, pad_x = 0, groups = 1;
};
// x [1,Cin,H,W] or [Cin,H,W]; w [Cout,Cin/groups,KH,KW]; returns [1,Cout,OH,OW].
Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor* bias, const Conv2dOptions& opt);
// conv2d with groups 1 as im2col + Eigen float32 GEMM, in row chunks of at most ~256 MB of
// im2col: the reference for networks with TFLOPs of dense convs (SNE-RoadSeg, 3.65 TFLOP at
// 1280x704), where conv2d()'s loops would take an hour. Checked against conv2d() in tests.
Tensor conv2d_im2col(const Tensor& x, const Tensor& w, const Tensor* bias, const Conv2dOptions& opt);
// Eval-mode BatchNorm2d of [1,C,H,W] (or [C,H,W]): (x - mean) / sqrt(var + eps) * gamma + beta.
Tensor batchnorm(const Tensor& x, const Tensor& gamma, const Tensor& beta, const Tensor& mean, const Tensor& var,
                 float eps);
// max_pool2d of [1,C,H,W]: floor mode, -inf padding (taps outside the input are skipped).
Tensor maxpool2d(const Tensor& x, int kernel, int stride, int pad);
// MaxPool2d(2, 2, return_indices=True) of [1,C,H,W] (floor mode): the pooled map and each
// maximum's window offset dy*2 + dx (as floats 0..3; PyTorch's flat index is (2oy+dy)*W + 2ox+dx).
// The window is visited row-major and a value wins only if strictly greater (or NaN): the first
// maximum wins, as in PyTorch.
std::pair<Tensor, Tensor> maxpool2x2_with_offsets(const Tensor& x);
// MaxUnpool2d(2, 2) of [1,C,h,w] with those offsets into a zero map of out_h x out_w (2h or
// 2h + 1: unpool5's output_size).
Tensor maxunpool2x2(const Tensor& x, const Tensor& offsets, int out_h, int out_w);
// [1,C_i,H,W] maps concatenated along channels, in the given order.
Tensor concat_channels(const std::vector<const Tensor*>& maps);
// [.., C, H, W] -> [.., C, OH, OW], bilinear, align_corners = True, with PyTorch's float32 index
// arithmetic: ratio = float(n-1)/float(out-1), s = ratio * o, i0 = floor(s), lambda = s - i0.
Tensor resize_bilinear_align_corners(const Tensor& x, int out_h, int out_w);
// [.., C, H, W] -> [.., C, OH, OW], bilinear, align_corners = False.
Tensor resize_bilinear(const Tensor& x, int out_h, int out_w);
// The folded decoder's tail, literally: z = relu(z1 + up(low[0]) + up(low[1]) + up(low[2])) in
// that order, up = resize_bilinear to h x w; returns z pred + pred_bias as [h*w, 4] tokens.
// z1 [h*w, C] and low[i] [low_h[i]*low_w[i], C] tokens; pred [C, 4]; pred_bias [4].
Tensor decoder_head(const Tensor& z1, int h, int w, const Tensor* const low[3], const int low_h[3], const int low_w[3],
                    const Tensor& pred, const Tensor& pred_bias);
// Multi-head attention without materialising more than one score row: q [N,C], k [M,C], v [M,C].
Tensor attention(const Tensor& q, const Tensor& k, const Tensor& v, int heads);
// [M, 2C] (the kv linear's output: K in columns [0, C), V in [C, 2C)) -> (K, V), each [M, C].
std::pair<Tensor, Tensor> split_kv(const Tensor& kv);
// Token layout helpers: [1,C,H,W] <-> [H*W, C].
Tensor chw_to_tokens(const Tensor& x);
// [1, C, H, W] -> [blocks_h * blocks_w, block*block*C rounded up to 4] tokens: token (by, bx),
// value (dy*block + dx)*C + c holds x[c, by*block - pad + dy, bx*block - pad + dx] (0 outside).
Tensor space_to_depth(const Tensor& x, int block, int pad, int blocks_h, int blocks_w);
// [R, C] -> [C, R]. (Device weight layouts belong to the GPU ops: host/ops/gpu_ops.hpp.)
Tensor transpose2d(const Tensor& x);
Tensor tokens_to_chw(const Tensor& tokens, int h, int w);

}  // namespace offnet::ref
