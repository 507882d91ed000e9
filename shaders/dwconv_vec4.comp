#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// dwconv_vec4: depthwise KxK convolution (stride 1, zero padding), + bias, optional exact GELU,
// on token maps: Out[p, c] = gelu(bias[c] + sum_{ky,kx} In[p + (ky-pad, kx-pad), c] * W[ky,kx,c]).
// Layouts: In and Out tokens [H*W, C] (channel fastest), C a multiple of 4; W in the device
// layout [(ky, kx), C] (ref::dwconv_weight_to_taps); bias [C].
// In, W and bias are read as RGBA32F texel buffers (vectorised sampler path on lavapipe).
// Work split: one invocation per (strip of STRIP pixels along x, group of 4 channels), channels
// fastest; a strip fetches each input texel of its window once. -DTILE_ROWS=4 (3x3 only): one
// per (tile of 4 x 4 pixels, group of 4 channels), below; with -DPAIR_STORE one per (tile, two
// adjacent groups of 4 channels).
#include "common.glsl"
#include "gelu.glsl"
#include "params/dwconv_vec4.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, In4)  // [H*W, C/4] texels
OFFNET_VEC4_INPUT(1, W4)   // [K*K, C/4] texels
OFFNET_VEC4_INPUT(2, Bias4)  // [C/4] texels
#ifdef PAIR_STORE
layout(std430, binding = 3) writeonly buffer OutBuf { OFFNET_STORED_PAIR Out_pairs[]; };  // two texels each
#else
layout(std430, binding = 3) writeonly buffer OutBuf { OFFNET_STORED_VEC4 Out4[]; };  // fp32 or fp16 (common.glsl)
#endif
layout(push_constant) uniform Push { DwConvVec4Params p; };

layout(constant_id = 0) const uint KERNEL = 3;  // kernel size, fixed per pipeline so loops unroll
const uint STRIP = 4u;  // output pixels along x per invocation: they share weight and input texels

#ifdef TILE_ROWS
// The 3x3 tile variant (dwconv_vec4_t4, the network's kernel; host/ops/dwconv_vec4.cpp picks it
// for every 3x3): an invocation computes a tile of TILE_ROWS (4) x 4 pixels of one channel
// group, each accumulator, tap and input texel a named variable (register_block.glsl's reason:
// no register array to fall into scratch). The tile's 6 x 6 input texels are each fetched once:
// 2.8 texel fetches a pixel against 6.75 for the strips, 1.2x faster on lavapipe (fetch-bound,
// docs/lavapipe-performance.md; 2-row tiles were 1.1x). Padding: a clamped fetch and a select,
// never a branch around a fetch.
#if TILE_ROWS == 4
#define FOR_OUT_ROWS(M, A) M(0, A) M(1, A) M(2, A) M(3, A)
#else
#error "TILE_ROWS must be 4"
#endif
#define FOR_X(M, A) M(0, A) M(1, A) M(2, A) M(3, A)
#define FOR_IN_COLS(M, A, S) M(0, A, S) M(1, A, S) M(2, A, S) M(3, A, S) M(4, A, S) M(5, A, S)
// Every name carries the channel group's suffix S: -DPAIR_STORE (dwconv_vec4_t4_pair) computes the
// tile for two adjacent channel groups (S = 0, 1) and stores each pixel's two texels as one pair
// (common.glsl's OFFNET_STORE_PAIR): the same 2.8 fetches a pixel, half the stores.
#define FOR_TAPS(M, S) M(0, 0, S) M(0, 1, S) M(0, 2, S) M(1, 0, S) M(1, 1, S) M(1, 2, S) M(2, 0, S) M(2, 1, S) M(2, 2, S)
#define DECLARE_TAP(KY, KX, S) const vec4 w_##KY##_##KX##_##S = OFFNET_FETCH(W4, (KY * 3 + KX) * c4_count + c4_##S);
#define DECLARE_ACC(X, R, S) vec4 acc_##R##_##X##_##S = bias_##S;
// Input column IC (x0 - 1 + IC) of input row IR (y0 - 1 + IR); zero outside the image.
#define FETCH_IN(IC, IR, S)                                                                      \
    const int ix_##IR##_##IC##_##S = x0 - 1 + IC;                                                \
    const bool ok_##IR##_##IC##_##S = row_ok_##IR##_##S && ix_##IR##_##IC##_##S >= 0 && ix_##IR##_##IC##_##S < int(p.width); \
    const vec4 raw_##IR##_##IC##_##S = OFFNET_FETCH(In4, (iy_c_##IR##_##S * int(p.width) + clamp(ix_##IR##_##IC##_##S, 0, int(p.width) - 1)) * int(c4_count) + int(c4_##S)); \
    const vec4 v_##IR##_##IC##_##S = ok_##IR##_##IC##_##S ? raw_##IR##_##IC##_##S : vec4(0.0);
// Tap (KY, KX) by constant indices (the nested selects fold away).
#define TAP(KY, KX, S) ((KY) == 0 ? ((KX) == 0 ? w_0_0_##S : (KX) == 1 ? w_0_1_##S : w_0_2_##S) :    \
                        (KY) == 1 ? ((KX) == 0 ? w_1_0_##S : (KX) == 1 ? w_1_1_##S : w_1_2_##S) :    \
                                    ((KX) == 0 ? w_2_0_##S : (KX) == 1 ? w_2_1_##S : w_2_2_##S))
// Output pixel (R, X) takes input (IR, IC) with tap (IR - R, IC - X) where that is a tap; the
// conditions are constants, folded by the compiler.
#define MAC_X(X, R, IR, IC, S)                                                                   \
    if (IR - R >= 0 && IR - R <= 2 && IC - X >= 0 && IC - X <= 2)                                \
        acc_##R##_##X##_##S = fma(v_##IR##_##IC##_##S, TAP(IR - R, IC - X, S), acc_##R##_##X##_##S);
#define MAC_ROW2(R, IR, IC, S) MAC_X(0, R, IR, IC, S) MAC_X(1, R, IR, IC, S) MAC_X(2, R, IR, IC, S) MAC_X(3, R, IR, IC, S)
#define USE_IN(IC, IR, S) MAC_ROW2(0, IR, IC, S) MAC_ROW2(1, IR, IC, S) MAC_ROW2(2, IR, IC, S) MAC_ROW2(3, IR, IC, S)
#define IN_ROW(IR, S)                                                                            \
    const int iy_##IR##_##S = y0 - 1 + IR;                                                       \
    const bool row_ok_##IR##_##S = iy_##IR##_##S >= 0 && iy_##IR##_##S < int(p.height);          \
    const int iy_c_##IR##_##S = clamp(iy_##IR##_##S, 0, int(p.height) - 1);                      \
    FOR_IN_COLS(FETCH_IN, IR, S)                                                                 \
    FOR_IN_COLS(USE_IN, IR, S)
#define TILE(S)                                                                                  \
    const vec4 bias_##S = OFFNET_FETCH(Bias4, c4_##S);                                        \
    FOR_TAPS(DECLARE_TAP, S)                                                                     \
    DECLARE_ACC(0, 0, S) DECLARE_ACC(1, 0, S) DECLARE_ACC(2, 0, S) DECLARE_ACC(3, 0, S)          \
    DECLARE_ACC(0, 1, S) DECLARE_ACC(1, 1, S) DECLARE_ACC(2, 1, S) DECLARE_ACC(3, 1, S)          \
    DECLARE_ACC(0, 2, S) DECLARE_ACC(1, 2, S) DECLARE_ACC(2, 2, S) DECLARE_ACC(3, 2, S)          \
    DECLARE_ACC(0, 3, S) DECLARE_ACC(1, 3, S) DECLARE_ACC(2, 3, S) DECLARE_ACC(3, 3, S)          \
    IN_ROW(0, S) IN_ROW(1, S) IN_ROW(2, S) IN_ROW(3, S) IN_ROW(4, S) IN_ROW(5, S)
#define ACTIVATE(A) if ((p.flags & DWCONV_GELU) != 0u) A = vec4(gelu(A.x), gelu(A.y), gelu(A.z), gelu(A.w));
#ifdef PAIR_STORE
#define STORE_X(X, R)                                                                            \
    if (y0 + R < int(p.height) && x0 + X < int(p.width)) {                                       \
        vec4 a0 = acc_##R##_##X##_0, a1 = acc_##R##_##X##_1;                                     \
        ACTIVATE(a0) ACTIVATE(a1)                                                                \
        Out_pairs[((uint(y0 + R) * p.width + uint(x0 + X)) * c4_count + c4_0) / 2u] = OFFNET_STORE_PAIR(a0, a1); \
    }
#else
#define STORE_X(X, R)                                                                            \
    if (y0 + R < int(p.height) && x0 + X < int(p.width)) {                                       \
        vec4 a = acc_##R##_##X##_0;                                                              \
        ACTIVATE(a)                                                                              \
        Out4[(uint(y0 + R) * p.width + uint(x0 + X)) * c4_count + c4_0] = OFFNET_STORE_VEC4(a);  \
    }
#endif
#define STORE_ROW(R, _) FOR_X(STORE_X, R)
#endif

#ifdef TILE_ROWS
void main() {
    const uint c4_count = p.channels / 4u;
    const uint tiles_per_row = (p.width + 3u) / 4u;
    const uint tile_rows = (p.height + TILE_ROWS - 1u) / TILE_ROWS;
#ifdef PAIR_STORE
    const uint groups = c4_count / 2u;  // pairs of channel groups (the host checks C % 8 == 0)
#else
    const uint groups = c4_count;
#endif
    OFFNET_FOR_EACH_INDEX(idx, tile_rows * tiles_per_row * groups) {
        const uint tile = idx / groups;
        const int y0 = int(tile / tiles_per_row) * TILE_ROWS;
        const int x0 = int((tile % tiles_per_row) * 4u);
#ifdef PAIR_STORE
        const uint c4_0 = (idx % groups) * 2u, c4_1 = c4_0 + 1u;
        TILE(0)
        TILE(1)
#else
        const uint c4_0 = idx % groups;
        TILE(0)
#endif
        FOR_OUT_ROWS(STORE_ROW, _)
    }
}
#else
void main() {
    const uint c4_count = p.channels / 4u;
    const uint strips_per_row = (p.width + STRIP - 1u) / STRIP;
    OFFNET_FOR_EACH_INDEX(idx, p.height * strips_per_row * c4_count) {
        const uint c4 = idx % c4_count;
        const uint strip = idx / c4_count;
        const int y = int(strip / strips_per_row);
        const int x0 = int((strip % strips_per_row) * STRIP);
        const vec4 bias = OFFNET_FETCH(Bias4, c4);
        vec4 acc[STRIP];
        for (uint i = 0u; i < STRIP; ++i) acc[i] = bias;
        for (uint ky = 0u; ky < KERNEL; ++ky) {
            const int iy = y + int(ky) - int(p.pad);
            if (iy < 0 || iy >= int(p.height)) continue;
            vec4 w[KERNEL];  // this kernel row's taps, fetched once per strip
            for (uint kx = 0u; kx < KERNEL; ++kx) w[kx] = OFFNET_FETCH(W4, (ky * KERNEL + kx) * c4_count + c4);
            // Input columns x0 - pad .. x0 + STRIP - 1 + pad of row iy, each fetched once.
            for (uint col = 0u; col < STRIP + KERNEL - 1u; ++col) {
                const int ix = x0 + int(col) - int(p.pad);
                if (ix < 0 || ix >= int(p.width)) continue;
                const vec4 v = OFFNET_FETCH(In4, (iy * int(p.width) + ix) * int(c4_count) + int(c4));
                for (uint i = 0u; i < STRIP; ++i) {
                    // Output pixel x0 + i reads column col with tap col - i (when it is a tap).
                    if (col >= i && col - i < KERNEL) acc[i] = fma(v, w[col - i], acc[i]);
                }
            }
        }
        for (uint i = 0u; i < STRIP; ++i) {
            const int x = x0 + int(i);
            if (x >= int(p.width)) break;
            vec4 a = acc[i];
            if ((p.flags & DWCONV_GELU) != 0u) a = vec4(gelu(a.x), gelu(a.y), gelu(a.z), gelu(a.w));
            Out4[(uint(y) * p.width + uint(x)) * c4_count + c4] = OFFNET_STORE_VEC4(a);
        }
    }
}
#endif
