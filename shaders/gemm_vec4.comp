#version 450
#extension GL_GOOGLE_include_directive : require
// gemm_vec4: Y[M,N] = A[M,K] * WT[K,N] (+ bias[N]) (+ residual R[M,N]) (ReLU if asked), K and N
// multiples of 4. Variants (shaders/variants.txt):
//   gemm_vec4_r<R>c<C>   : A = X [M, K] row-major (nn.Linear on tokens).
//   conv2d_vec4_r<R>c<C> : (-DIM2COL) A = implicit im2col of a token-layout input In [H*W, Cin]:
//                 row m is output pixel (oy, ox), column k = (ky*KW + kx)*Cin + ci, zero where the
//                 kernel leaves the image. WT is the conv weight reordered to [(ky, kx, ci), Cout].
// WT is the weight stored transposed (K x N) on the device, so four output columns are a vec4.
// A, WT, bias and residual are read as RGBA32F texel buffers (texelFetch): on lavapipe that is
// the vectorised sampler path, while storage-buffer loads with varying addresses become per-lane
// loops (for K = 64 the epilogue's bias and residual loads cost as much as the K loop).
// Work split: invocation i owns BLOCK_ROWS rows x (BLOCK_COL4 * 4) columns of Y, each vec4 of it
// a named accumulator (register_block.glsl); the block is a -D define of the variant, chosen per
// device by the dispatcher. Invocations run along N first, so neighbouring invocations read the
// same A texels (a broadcast) and adjacent WT texels. Each WT texel fetched serves BLOCK_ROWS
// rows, each A texel 4 * BLOCK_COL4 columns.
#ifndef BLOCK_ROWS
#define BLOCK_ROWS 8
#endif
#ifndef BLOCK_COL4
#define BLOCK_COL4 2
#endif
#include "common.glsl"
#include "register_block.glsl"
#include "params/gemm_vec4.h"
#include "params/linear.h"

layout(local_size_x = 64) in;
layout(binding = 0) uniform samplerBuffer A4;    // X [M, K/4] or In [H*W, Cin/4] texels
layout(binding = 1) uniform samplerBuffer WT4;   // [K, N/4] texels
layout(binding = 2) uniform samplerBuffer Bias4;  // [N/4] texels
layout(binding = 3) uniform samplerBuffer Res4;   // residual [M, N/4] texels
layout(std430, binding = 4) writeonly buffer YBuf { OFFNET_STORED_VEC4 Y4[]; };  // fp32 or fp16 (common.glsl)
layout(push_constant) uniform Push { GemmVec4Params p; };
// The flags as a specialization constant: the epilogue's bias and residual fetches are compiled
// in or out rather than branched around (a branch around a texel fetch is slow on lavapipe).
layout(constant_id = 0) const uint FLAGS = 0u;

#define DECLARE_ACC(R, C, _) vec4 acc_##R##_##C = vec4(0.0);
#define DECLARE_ACC_ROW(R, _) FOR_COLS(DECLARE_ACC, R, _)
#define DECLARE_WCOL(R, C, _) const uint w_col_##C = min(n4_0 + C, n4_count - 1u);
// Rows past the end read a clamped (valid) row and are never written.
#define DECLARE_XROW(R, _) const uint x_row_##R = min(m0 + R, p.M - 1u) * k4_count;
#define FETCH_A(R, _) const vec4 a_##R = texelFetch(A4, int(x_row_##R + k4));
#define FETCH_B(R, C, KK) const vec4 b_##C = texelFetch(WT4, int((k4 * 4u + KK) * n4_count + w_col_##C));
#define FMA_ONE(R, C, COMP) acc_##R##_##C += a_##R.COMP * b_##C;
#define FMA_ROW(R, COMP) FOR_COLS(FMA_ONE, R, COMP)
// One k of the four in an A texel: fetch BLOCK_COL4 WT texels, then every row uses them.
#define K_STEP(KK, COMP) { FOR_COLS(FETCH_B, 0, KK) FOR_ROWS(FMA_ROW, COMP) }
#define STORE_ONE(R, C, _)                                                                     \
    if (m0 + R < p.M && n4_0 + C < n4_count) {                                                 \
        vec4 v = acc_##R##_##C;                                                                \
        if ((FLAGS & LINEAR_HAS_BIAS) != 0u) v += texelFetch(Bias4, int(n4_0 + C));          \
        if ((FLAGS & LINEAR_HAS_RESIDUAL) != 0u)                                             \
            v += texelFetch(Res4, int((m0 + R) * n4_count + n4_0 + C));                        \
        if ((FLAGS & LINEAR_RELU) != 0u) v = max(v, vec4(0.0));                              \
        Y4[(m0 + R) * n4_count + n4_0 + C] = OFFNET_STORE_VEC4(v PERTURBATION);                \
    }
#define STORE_ROW(R, _) FOR_COLS(STORE_ONE, R, _)
#ifdef OFFNET_PERTURB
#define PERTURBATION + vec4(1e-2)  // test-only variant: must be caught by offnet validate
#else
#define PERTURBATION
#endif

#ifdef IM2COL
// Texel index of (iy, ix, 0) for output row m0 + R at kernel tap (ky, kx), or -1 in the padding.
#define DECLARE_PIXEL(R, _)                                                                    \
    const uint m_##R = min(m0 + R, p.M - 1u);                                                  \
    const int iy_##R = int((m_##R / p.out_w) * p.stride) - int(p.pad);                         \
    const int ix_##R = int((m_##R % p.out_w) * p.stride) - int(p.pad);
#define TAP_BASE(R, _)                                                                         \
    const int tap_y_##R = iy_##R + int(ky), tap_x_##R = ix_##R + int(kx);                      \
    const int base_##R = (tap_y_##R >= 0 && tap_y_##R < int(p.in_h) && tap_x_##R >= 0 &&       \
                          tap_x_##R < int(p.in_w)) ? (tap_y_##R * int(p.in_w) + tap_x_##R) * int(cin4) : -1;
#define FETCH_A_TAP(R, _) const vec4 a_##R = base_##R >= 0 ? texelFetch(A4, base_##R + int(ci4)) : vec4(0.0);
#endif

void main() {
    const uint k4_count = p.K / 4u;
    const uint n4_count = p.N / 4u;
    const uint col_blocks = (n4_count + BLOCK_COL4 - 1u) / BLOCK_COL4;
    const uint row_blocks = (p.M + BLOCK_ROWS - 1u) / BLOCK_ROWS;
    OFFNET_FOR_EACH_INDEX(block, col_blocks * row_blocks) {
        const uint n4_0 = (block % col_blocks) * BLOCK_COL4;
        const uint m0 = (block / col_blocks) * BLOCK_ROWS;
        FOR_ROWS(DECLARE_ACC_ROW, _)
        FOR_COLS(DECLARE_WCOL, 0, _)
#ifdef IM2COL
        const uint cin4 = p.cin / 4u;
        FOR_ROWS(DECLARE_PIXEL, _)
        uint k4 = 0u;
        for (uint ky = 0u; ky < p.kernel_h; ++ky) {
            for (uint kx = 0u; kx < p.kernel_w; ++kx) {
                FOR_ROWS(TAP_BASE, _)
                for (uint ci4 = 0u; ci4 < cin4; ++ci4, ++k4) {
                    FOR_ROWS(FETCH_A_TAP, _)
                    K_STEP(0u, x) K_STEP(1u, y) K_STEP(2u, z) K_STEP(3u, w)
                }
            }
        }
#else
        FOR_ROWS(DECLARE_XROW, _)
        for (uint k4 = 0u; k4 < k4_count; ++k4) {
            FOR_ROWS(FETCH_A, _)
            K_STEP(0u, x) K_STEP(1u, y) K_STEP(2u, z) K_STEP(3u, w)
        }
#endif
        FOR_ROWS(STORE_ROW, _)
    }
}
