#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Y[M,N] = X[M,K] * W[N,K]^T (+ bias[N]) (+ residual[M,N]), optional ReLU.
struct LinearParams {
    uint M;
    uint N;
    uint K;
    uint flags;  // LINEAR_* bits below
};
OFFNET_PARAMS_END
#define LINEAR_HAS_BIAS 1u
#define LINEAR_HAS_RESIDUAL 2u
#define LINEAR_RELU 4u
#define LINEAR_POST_ADD 8u   // gemm_vec4 only: + post_add after the ReLU
#define LINEAR_POST_HALF 16u // gemm_vec4 only: then * 0.5 (FuseNet's mean fusion (y + x) / 2)
