#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// gemm_vec4: Y[M,N] = A[M,K] * WT[K,N] (+ bias[N]) (+ residual R[M,N]) (ReLU if asked), K and N
// multiples of 4. Variants (shaders/variants.txt):
//   gemm_vec4_r<R>c<C>   : A = X [M, K] row-major (nn.Linear on tokens).
//   conv2d_vec4_r<R>c<C> : (-DIM2COL) A = implicit im2col of a token-layout input In [H*W, Cin]:
//                 row m is output pixel (oy, ox), column k = (ky*KW + kx)*Cin + ci, zero where the
//                 kernel leaves the image. WT is the conv weight reordered to [(ky, kx, ci), Cout].
//   conv2d_vec4_up2*   : (-DIM2COL -DUPSAMPLE2) the same, of the input upsampled x2 bilinearly with
//                 align_corners=True (in_h x in_w is the upsampled size, src_h x src_w the stored
//                 one): each im2col texel is interpolated from four stored texels, so the
//                 upsampled map (up to 230 MB at 1280x704) is never stored.
//   conv2d_vec4_unpool2* : (-DIM2COL -DUNPOOL2) the same, of the input max-unpooled x2 (FuseNet's
//                 decoder): in_h x in_w is the unpooled size (2 src or 2 src + 1: unpool5's
//                 output_size), src_h x src_w the pooled one; Idx holds, per pooled texel, the 2-bit
//                 window offset dy*2+dx of each of its 4 channels (maxpool2x2_indices); the tap
//                 (ty, tx) takes the pooled value where its offset is (ty&1)*2 + (tx&1), else 0.
//   gemm_vec4_r16c<C>_muladd, gemm_vec4_r16c<C>_sg<S> : bench --ops probes of the inner product
//                 (-DPLAIN_MUL_ADD: `acc += a * b` instead of fma(); -DSUBGROUP_A=S: A broadcast
//                 across a subgroup of fixed size S), linear only (KernelTuning::gemm_formulation).
// Strided views (SNE-RoadSeg's concat-as-channel-slices): A's rows (pixels) are a_stride4 texels
// apart starting at texel a_offset4; Y's rows y_stride4 texels apart starting at y_offset4. A
// dispatch may cover output rows [m_begin, m_begin + M) only, with Y bound from row m_begin (so
// no Y binding exceeds maxStorageBufferRange); A, residual and post_add are indexed by the global
// row. Epilogue order: acc + bias + residual, ReLU, + post_add (SNE-RoadSeg's stream fusion:
// relu(bn(conv) + shortcut) + other stream).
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
#ifdef SUBGROUP_A
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_ballot : require
#endif
#include "common.glsl"
#include "register_block.glsl"
#include "params/gemm_vec4.h"
#include "params/linear.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, A4)    // X [M, K/4] or In [H*W, Cin/4] texels
OFFNET_VEC4_INPUT(1, WT4)   // [K, N/4] texels
OFFNET_VEC4_INPUT(2, Bias4)  // [N/4] texels
OFFNET_VEC4_INPUT(3, Res4)   // residual [M, N/4] texels
#ifdef PAIR_STORE
// -DPAIR_STORE (the _pair variants; 16 x 4 blocks, chosen by the dispatcher where the device has
// shaderInt64 and the output's texel columns, offset and row stride are even): each pair of
// adjacent output texels is one store (common.glsl's OFFNET_STORE_PAIR).
layout(std430, binding = 4) writeonly buffer YBuf { OFFNET_STORED_PAIR Y_pairs[]; };  // two output texels each
#else
layout(std430, binding = 4) writeonly buffer YBuf { OFFNET_STORED_VEC4 Y4[]; };  // fp32 or fp16 (common.glsl)
#endif
OFFNET_VEC4_INPUT(5, Post4)  // post_add [M_total, N/4] texels
#ifdef UNPOOL2
OFFNET_UINT_INPUT(6, Idx)   // [src_h*src_w, Cin/4] packed window offsets (R32UI)
#endif
layout(push_constant) uniform Push { GemmVec4Params p; };
// The flags as a specialization constant: the epilogue's bias and residual fetches are compiled
// in or out rather than branched around (a branch around a texel fetch is slow on lavapipe).
layout(constant_id = 0) const uint FLAGS = 0u;

#define DECLARE_ACC(R, C, _) vec4 acc_##R##_##C = vec4(0.0);
#define DECLARE_ACC_ROW(R, _) FOR_COLS(DECLARE_ACC, R, _)
#define DECLARE_WCOL(R, C, _) const uint w_col_##C = min(n4_0 + C, n4_count - 1u);
// Rows past the end read a clamped (valid) row and are never written.
#define DECLARE_XROW(R, _) const uint x_row_##R = (p.m_begin + min(m0 + R, p.M - 1u)) * p.a_stride4 + p.a_offset4;
#ifdef SUBGROUP_A
// Probe (bench --ops, KernelTuning::gemm_formulation = "subgroup-a"; slower on lavapipe 22.3):
// lane l fetches row m0 + j*SUBGROUP_A + l of the block (j < A_FETCHES); row R is then lane
// R % SUBGROUP_A's fetch R / SUBGROUP_A, broadcast (a constant lane: one shuffle per component).
#define A_FETCHES ((BLOCK_ROWS + SUBGROUP_A - 1) / SUBGROUP_A)
#define FETCH_A_MINE(J) const vec4 a_mine_##J = OFFNET_FETCH(A4, x_mine_##J + k4);
#define FETCH_A(R, _) const vec4 a_##R = subgroupBroadcast(A_MINE_OF(R), uint(R % SUBGROUP_A));
#define DECLARE_A_MINE(J) const uint x_mine_##J = (p.m_begin + min(m0 + J * SUBGROUP_A + lane, p.M - 1u)) * p.a_stride4 + p.a_offset4;
#if A_FETCHES == 1
#define FOR_A_FETCHES(M) M(0)
#define A_MINE_OF(R) a_mine_0
#elif A_FETCHES == 2
#define FOR_A_FETCHES(M) M(0) M(1)
#define A_MINE_OF(R) ((R) < SUBGROUP_A ? a_mine_0 : a_mine_1)
#elif A_FETCHES == 4
#define FOR_A_FETCHES(M) M(0) M(1) M(2) M(3)
#define A_MINE_OF(R) ((R) < SUBGROUP_A ? a_mine_0 : (R) < 2 * SUBGROUP_A ? a_mine_1 : (R) < 3 * SUBGROUP_A ? a_mine_2 : a_mine_3)
#else
#error "SUBGROUP_A: BLOCK_ROWS / SUBGROUP_A must be 1, 2 or 4"
#endif
#else
#define FETCH_A(R, _) const vec4 a_##R = OFFNET_FETCH(A4, x_row_##R + k4);
#endif
// One A texel's four k: the 4 x BLOCK_COL4 WT texels first, then each accumulator takes its
// four products in a row, so that an accumulator the compiler keeps on the stack (16 x 4
// blocks are 256 vector registers a lane) is loaded and stored once per four k, not four times.
#define FETCH_B(R, C, _) const vec4 b0_##C = OFFNET_FETCH(WT4, (k4 * 4u + 0u) * n4_count + w_col_##C); \
    const vec4 b1_##C = OFFNET_FETCH(WT4, (k4 * 4u + 1u) * n4_count + w_col_##C);                    \
    const vec4 b2_##C = OFFNET_FETCH(WT4, (k4 * 4u + 2u) * n4_count + w_col_##C);                    \
    const vec4 b3_##C = OFFNET_FETCH(WT4, (k4 * 4u + 3u) * n4_count + w_col_##C);
// fma(), not `acc += a * b`: on lavapipe (Mesa 22.3, LLVM 15) the one-k-at-a-time kernel written
// with fma() ran up to 2.4x faster on the network's shapes (at 512 its mul/add form was compiled
// to 256-bit halves). With the four-k order above the two forms are within ~20% of each other,
// each ahead on some shapes (docs/lavapipe-performance.md); fma stays, for the stage-1 fc1.
// -DPLAIN_MUL_ADD builds the mul/add form (same order) as a bench --ops probe.
#ifdef PLAIN_MUL_ADD
#define FMA_ONE(R, C, _) acc_##R##_##C += a_##R.x * b0_##C + a_##R.y * b1_##C + a_##R.z * b2_##C + a_##R.w * b3_##C;
#else
#define FMA_ONE(R, C, _)                                                                          \
    acc_##R##_##C = fma(vec4(a_##R.x), b0_##C, acc_##R##_##C);                                    \
    acc_##R##_##C = fma(vec4(a_##R.y), b1_##C, acc_##R##_##C);                                    \
    acc_##R##_##C = fma(vec4(a_##R.z), b2_##C, acc_##R##_##C);                                    \
    acc_##R##_##C = fma(vec4(a_##R.w), b3_##C, acc_##R##_##C);
#endif
#define FMA_ROW(R, _) FOR_COLS(FMA_ONE, R, _)
#define K_STEP4 { FOR_COLS(FETCH_B, 0, _) FOR_ROWS(FMA_ROW, _) }
// The epilogue of output texel (row m of the whole output, texel column n4).
#define EPILOGUE(V, M, N4)                                                                     \
    if ((FLAGS & LINEAR_HAS_BIAS) != 0u) V += OFFNET_FETCH(Bias4, N4);                    \
    if ((FLAGS & LINEAR_HAS_RESIDUAL) != 0u) V += OFFNET_FETCH(Res4, (M) * n4_count + (N4)); \
    if ((FLAGS & LINEAR_RELU) != 0u) V = max(V, vec4(0.0));                                  \
    if ((FLAGS & LINEAR_POST_ADD) != 0u) V += OFFNET_FETCH(Post4, (M) * n4_count + (N4));   \
    if ((FLAGS & LINEAR_POST_HALF) != 0u) V *= 0.5;
#ifdef PAIR_STORE
#if BLOCK_COL4 != 4
#error "PAIR_STORE needs 4-texel column blocks"
#endif
// n4_count is even and n4_0 a multiple of 4, so texel C0 + 1 = C1 exists wherever C0 does.
#define STORE_ROW(R, _) STORE_PAIR_R(R, 0, 1) STORE_PAIR_R(R, 2, 3)
#define STORE_PAIR_R(R, C0, C1)                                                                \
    if (m0 + R < p.M && n4_0 + C0 < n4_count) {                                                \
        vec4 v0 = acc_##R##_##C0, v1 = acc_##R##_##C1;                                         \
        EPILOGUE(v0, p.m_begin + m0 + R, n4_0 + C0)                                            \
        EPILOGUE(v1, p.m_begin + m0 + R, n4_0 + C1)                                            \
        Y_pairs[((m0 + R) * p.y_stride4 + p.y_offset4 + n4_0 + C0) / 2u] = OFFNET_STORE_PAIR(v0, v1);  \
    }
#else
#define STORE_ONE(R, C, _)                                                                     \
    if (m0 + R < p.M && n4_0 + C < n4_count) {                                                 \
        vec4 v = acc_##R##_##C;                                                                \
        EPILOGUE(v, p.m_begin + m0 + R, n4_0 + C)                                              \
        Y4[(m0 + R) * p.y_stride4 + p.y_offset4 + n4_0 + C] = OFFNET_STORE_VEC4(v PERTURBATION); \
    }
#define STORE_ROW(R, _) FOR_COLS(STORE_ONE, R, _)
#endif
#ifdef OFFNET_PERTURB
#define PERTURBATION + vec4(1e-2)  // test-only variant: must be caught by offnet validate
#else
#define PERTURBATION
#endif

#ifdef IM2COL
#define DECLARE_PIXEL(R, _)                                                                    \
    const uint m_##R = p.m_begin + min(m0 + R, p.M - 1u);                                      \
    const int iy_##R = int((m_##R / p.out_w) * p.stride) - int(p.pad);                         \
    const int ix_##R = int((m_##R % p.out_w) * p.stride) - int(p.pad);
#if defined(UNPOOL2)
// The unpooled tap (ty, tx) reads pooled pixel (ty/2, tx/2) (none past the pooled size: unpool5's
// odd last row/column is zero) and keeps each channel whose saved offset is this tap's.
#define TAP_BASE(R, _)                                                                         \
    const int tap_y_##R = iy_##R + int(ky), tap_x_##R = ix_##R + int(kx);                      \
    const bool in_##R = tap_y_##R >= 0 && tap_y_##R < int(p.in_h) && tap_x_##R >= 0 &&         \
                        tap_x_##R < int(p.in_w) && (tap_y_##R >> 1) < int(p.src_h) &&          \
                        (tap_x_##R >> 1) < int(p.src_w);                                       \
    const int pix_##R = in_##R ? (tap_y_##R >> 1) * int(p.src_w) + (tap_x_##R >> 1) : 0;       \
    const uint want_##R = uint(((tap_y_##R & 1) << 1) | (tap_x_##R & 1));
#define FETCH_A_TAP(R, _)                                                                      \
    vec4 a_##R = vec4(0.0);                                                                    \
    if (in_##R) {                                                                              \
        const uint o = OFFNET_FETCH_UINT(Idx, pix_##R * int(cin4) + int(ci4));                      \
        const bvec4 hit = equal(uvec4(o, o >> 2u, o >> 4u, o >> 6u) & uvec4(3u), uvec4(want_##R)); \
        a_##R = mix(vec4(0.0), OFFNET_FETCH(A4, pix_##R * int(p.a_stride4) + int(p.a_offset4) + int(ci4)), hit); \
    }
#elif !defined(UPSAMPLE2)
// Texel index of (iy, ix, channel 0) for output row m0 + R at kernel tap (ky, kx), or -1 in the
// padding.
#define TAP_BASE(R, _)                                                                         \
    const int tap_y_##R = iy_##R + int(ky), tap_x_##R = ix_##R + int(kx);                      \
    const int base_##R = (tap_y_##R >= 0 && tap_y_##R < int(p.in_h) && tap_x_##R >= 0 &&       \
                          tap_x_##R < int(p.in_w)) ? (tap_y_##R * int(p.in_w) + tap_x_##R) * int(p.a_stride4) + int(p.a_offset4) : -1;
#define FETCH_A_TAP(R, _) const vec4 a_##R = base_##R >= 0 ? OFFNET_FETCH(A4, base_##R + int(ci4)) : vec4(0.0);
#else
// The upsampled tap (ty, tx) reads stored rows y0, y1 and columns x0, x1 with weights as
// PyTorch's upsample_bilinear2d (align_corners=True): s = ratio * t in float32 (ratio computed on
// the host as float(n-1)/float(2n-1)), i0 = floor(s), i1 = min(i0+1, n-1), lambda = s - i0;
// out = (1-ly)((1-lx) v00 + lx v01) + ly((1-lx) v10 + lx v11). `precise`: no contraction into
// FMAs, so s and lambda are PyTorch's bits.
#define TAP_BASE(R, _)                                                                         \
    const int tap_y_##R = iy_##R + int(ky), tap_x_##R = ix_##R + int(kx);                      \
    const bool in_##R = tap_y_##R >= 0 && tap_y_##R < int(p.in_h) && tap_x_##R >= 0 &&         \
                        tap_x_##R < int(p.in_w);                                               \
    precise const float sy_##R = p.ratio_y * float(max(tap_y_##R, 0));                        \
    precise const float sx_##R = p.ratio_x * float(max(tap_x_##R, 0));                        \
    const int y0_##R = int(sy_##R), x0_##R = int(sx_##R);                                      \
    precise const float ly_##R = sy_##R - float(y0_##R);                                       \
    precise const float lx_##R = sx_##R - float(x0_##R);                                       \
    const int y1_##R = min(y0_##R + 1, int(p.src_h) - 1), x1_##R = min(x0_##R + 1, int(p.src_w) - 1); \
    const int b00_##R = (y0_##R * int(p.src_w) + x0_##R) * int(p.a_stride4) + int(p.a_offset4);  \
    const int b01_##R = (y0_##R * int(p.src_w) + x1_##R) * int(p.a_stride4) + int(p.a_offset4);  \
    const int b10_##R = (y1_##R * int(p.src_w) + x0_##R) * int(p.a_stride4) + int(p.a_offset4);  \
    const int b11_##R = (y1_##R * int(p.src_w) + x1_##R) * int(p.a_stride4) + int(p.a_offset4);
#define FETCH_A_TAP(R, _)                                                                      \
    vec4 a_##R = vec4(0.0);                                                                    \
    if (in_##R) {                                                                              \
        precise vec4 top = (1.0 - lx_##R) * OFFNET_FETCH(A4, b00_##R + int(ci4)) +               \
                           lx_##R * OFFNET_FETCH(A4, b01_##R + int(ci4));                        \
        precise vec4 bottom = (1.0 - lx_##R) * OFFNET_FETCH(A4, b10_##R + int(ci4)) +            \
                              lx_##R * OFFNET_FETCH(A4, b11_##R + int(ci4));                     \
        precise vec4 v = (1.0 - ly_##R) * top + ly_##R * bottom;                               \
        a_##R = v;                                                                             \
    }
#endif
#endif

void main() {
    const uint k4_count = p.K / 4u;
    const uint n4_count = p.N / 4u;
    const uint col_blocks = (n4_count + BLOCK_COL4 - 1u) / BLOCK_COL4;
    const uint row_blocks = (p.M + BLOCK_ROWS - 1u) / BLOCK_ROWS;
#ifdef SUBGROUP_A
    // A subgroup shares one row block (its lanes broadcast A to each other) and covers
    // SUBGROUP_A column blocks a pass; lanes past the last column block compute clamped columns
    // and store nothing. Every lane of a subgroup runs the same iterations (the total is a
    // multiple of the subgroup size, and so is the grid-stride step). item % SUBGROUP_A is the
    // subgroup lane: lavapipe, the only device this probe runs on, fills subgroups in order.
    const uint col_passes = (col_blocks + SUBGROUP_A - 1u) / SUBGROUP_A;
    OFFNET_FOR_EACH_INDEX(item, col_passes * row_blocks * SUBGROUP_A) {
        const uint lane = item % SUBGROUP_A, pass = item / SUBGROUP_A;
        const uint n4_0 = ((pass % col_passes) * SUBGROUP_A + lane) * BLOCK_COL4;
        const uint m0 = (pass / col_passes) * BLOCK_ROWS;
#else
    OFFNET_FOR_EACH_INDEX(block, col_blocks * row_blocks) {
        const uint n4_0 = (block % col_blocks) * BLOCK_COL4;
        const uint m0 = (block / col_blocks) * BLOCK_ROWS;
#endif
        FOR_ROWS(DECLARE_ACC_ROW, _)
        FOR_COLS(DECLARE_WCOL, 0, _)
#ifdef IM2COL
        const uint cin4 = p.cin / 4u;  // channels taken from each pixel (a prefix of a_stride4)
        FOR_ROWS(DECLARE_PIXEL, _)
        uint k4 = 0u;
        for (uint ky = 0u; ky < p.kernel_h; ++ky) {
            for (uint kx = 0u; kx < p.kernel_w; ++kx) {
                FOR_ROWS(TAP_BASE, _)
                for (uint ci4 = 0u; ci4 < cin4; ++ci4, ++k4) {
                    FOR_ROWS(FETCH_A_TAP, _)
                    K_STEP4
                }
            }
        }
#else
#ifdef SUBGROUP_A
        FOR_A_FETCHES(DECLARE_A_MINE)
        for (uint k4 = 0u; k4 < k4_count; ++k4) {
            FOR_A_FETCHES(FETCH_A_MINE)
            FOR_ROWS(FETCH_A, _)
#else
        FOR_ROWS(DECLARE_XROW, _)
        for (uint k4 = 0u; k4 < k4_count; ++k4) {
            FOR_ROWS(FETCH_A, _)
#endif
            K_STEP4
        }
#endif
        FOR_ROWS(STORE_ROW, _)
    }
}
