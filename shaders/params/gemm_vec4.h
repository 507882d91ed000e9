#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Register-blocked GEMM on vec4 texels: Y[M,N] = A[M,K] * WT[K,N] (+ bias) (+ residual) (ReLU).
// A is X itself (variant gemm_vec4) or the implicit im2col matrix of a token-layout input
// (variant conv2d_vec4: row m = output pixel, column k = (ky, kx, ci), zero outside the image;
// conv2d_vec4_up2: the same of the x2 align_corners upsampled input). Strides and offsets in
// texels (4 values); see shaders/gemm_vec4.comp.
struct GemmVec4Params {
    uint M;
    uint N;
    uint K;
    uint flags;  // LINEAR_* bits (params/linear.h)
    // conv2d_vec4 only:
    uint in_h;
    uint in_w;
    uint cin;
    uint out_w;
    uint kernel_h;
    uint kernel_w;
    uint stride;
    uint pad;
    // Views and chunking (every variant):
    uint a_stride4;  // texels from one row (pixel) of A / In to the next
    uint a_offset4;  // texel of channel 0 in each row
    uint y_stride4;  // texels from one row of Y to the next
    uint y_offset4;  // texel of column 0 in each row
    uint m_begin;    // global row of this dispatch's first row (Y is bound from there)
    // conv2d_vec4_up2 / conv2d_vec4_unpool2 only: stored (pooled) size of the input; up2: the
    // align_corners ratios.
    uint src_h;
    uint src_w;
    float ratio_y;   // float(src_h - 1) / float(in_h - 1)
    float ratio_x;
};
OFFNET_PARAMS_END
