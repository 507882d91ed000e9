#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Register-blocked GEMM on vec4 texels: Y[M,N] = A[M,K] * WT[K,N] (+ bias) (+ residual) (ReLU).
// A is X itself (variant linear_vec4) or the implicit im2col matrix of a token-layout input
// (variant conv2d_vec4: row m = output pixel, column k = (ky, kx, ci), zero outside the image).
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
};
OFFNET_PARAMS_END
