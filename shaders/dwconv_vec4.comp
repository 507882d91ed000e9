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
// per (tile of 4 x 4 pixels, group of 4 channels), below.
#include "common.glsl"
#include "gelu.glsl"
#include "params/dwconv_vec4.h"

layout(local_size_x = 64) in;
layout(binding = 0) uniform textureBuffer In4;  // [H*W, C/4] texels
layout(binding = 1) uniform textureBuffer W4;   // [K*K, C/4] texels
layout(binding = 2) uniform textureBuffer Bias4;  // [C/4] texels
layout(std430, binding = 3) writeonly buffer OutBuf { OFFNET_STORED_VEC4 Out4[]; };  // fp32 or fp16 (common.glsl)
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
#define FOR_IN_ROWS(M) M(0) M(1) M(2) M(3) M(4) M(5)
#define FOR_OUT_ROWS(M, A) M(0, A) M(1, A) M(2, A) M(3, A)
#define FOR_OUT_ROWS2(M, A, B) M(0, A, B) M(1, A, B) M(2, A, B) M(3, A, B)
#else
#error "TILE_ROWS must be 4"
#endif
#define FOR_X(M, A) M(0, A) M(1, A) M(2, A) M(3, A)
#define FOR_IN_COLS(M, A) M(0, A) M(1, A) M(2, A) M(3, A) M(4, A) M(5, A)
#define FOR_TAPS(M) M(0, 0) M(0, 1) M(0, 2) M(1, 0) M(1, 1) M(1, 2) M(2, 0) M(2, 1) M(2, 2)
#define DECLARE_TAP(KY, KX) const vec4 w_##KY##_##KX = texelFetch(W4, int((KY * 3 + KX) * c4_count + c4));
#define DECLARE_ACC(X, R) vec4 acc_##R##_##X = bias;
#define DECLARE_ACC_ROW(R, _) FOR_X(DECLARE_ACC, R)
// Input column IC (x0 - 1 + IC) of input row IR (y0 - 1 + IR); zero outside the image.
#define FETCH_IN(IC, IR)                                                                         \
    const int ix_##IR##_##IC = x0 - 1 + IC;                                                      \
    const bool ok_##IR##_##IC = row_ok_##IR && ix_##IR##_##IC >= 0 && ix_##IR##_##IC < int(p.width); \
    const vec4 raw_##IR##_##IC = texelFetch(In4, (iy_c_##IR * int(p.width) + clamp(ix_##IR##_##IC, 0, int(p.width) - 1)) * int(c4_count) + int(c4)); \
    const vec4 v_##IR##_##IC = ok_##IR##_##IC ? raw_##IR##_##IC : vec4(0.0);
// Tap (KY, KX) by constant indices (the nested selects fold away).
#define TAP(KY, KX) ((KY) == 0 ? ((KX) == 0 ? w_0_0 : (KX) == 1 ? w_0_1 : w_0_2) :           \
                     (KY) == 1 ? ((KX) == 0 ? w_1_0 : (KX) == 1 ? w_1_1 : w_1_2) :           \
                                 ((KX) == 0 ? w_2_0 : (KX) == 1 ? w_2_1 : w_2_2))
// Output pixel (R, X) takes input (IR, IC) with tap (IR - R, IC - X) where that is a tap; the
// conditions are constants, folded by the compiler.
#define MAC_X(X, R, IR, IC)                                                                      \
    if (IR - R >= 0 && IR - R <= 2 && IC - X >= 0 && IC - X <= 2)                                \
        acc_##R##_##X = fma(v_##IR##_##IC, TAP(IR - R, IC - X), acc_##R##_##X);
#define MAC_ROW2(R, IR, IC) FOR_X4(MAC_X, R, IR, IC)
#define FOR_X4(M, R, IR, IC) M(0, R, IR, IC) M(1, R, IR, IC) M(2, R, IR, IC) M(3, R, IR, IC)
#define USE_IN(IC, IR) FOR_OUT_ROWS2(MAC_ROW2, IR, IC)
#define IN_ROW(IR)                                                                               \
    const int iy_##IR = y0 - 1 + IR;                                                             \
    const bool row_ok_##IR = iy_##IR >= 0 && iy_##IR < int(p.height);                            \
    const int iy_c_##IR = clamp(iy_##IR, 0, int(p.height) - 1);                                  \
    FOR_IN_COLS(FETCH_IN, IR)                                                                    \
    FOR_IN_COLS(USE_IN, IR)
#define STORE_X(X, R)                                                                            \
    if (y0 + R < int(p.height) && x0 + X < int(p.width)) {                                       \
        vec4 a = acc_##R##_##X;                                                                  \
        if ((p.flags & DWCONV_GELU) != 0u) a = vec4(gelu(a.x), gelu(a.y), gelu(a.z), gelu(a.w)); \
        Out4[(uint(y0 + R) * p.width + uint(x0 + X)) * c4_count + c4] = OFFNET_STORE_VEC4(a);    \
    }
#define STORE_ROW(R, _) FOR_X(STORE_X, R)
#endif

#ifdef TILE_ROWS
void main() {
    const uint c4_count = p.channels / 4u;
    const uint tiles_per_row = (p.width + 3u) / 4u;
    const uint tile_rows = (p.height + TILE_ROWS - 1u) / TILE_ROWS;
    OFFNET_FOR_EACH_INDEX(idx, tile_rows * tiles_per_row * c4_count) {
        const uint c4 = idx % c4_count;
        const uint tile = idx / c4_count;
        const int y0 = int(tile / tiles_per_row) * TILE_ROWS;
        const int x0 = int((tile % tiles_per_row) * 4u);
        const vec4 bias = texelFetch(Bias4, int(c4));
        FOR_TAPS(DECLARE_TAP)
        FOR_OUT_ROWS(DECLARE_ACC_ROW, _)
        FOR_IN_ROWS(IN_ROW)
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
        const vec4 bias = texelFetch(Bias4, int(c4));
        vec4 acc[STRIP];
        for (uint i = 0u; i < STRIP; ++i) acc[i] = bias;
        for (uint ky = 0u; ky < KERNEL; ++ky) {
            const int iy = y + int(ky) - int(p.pad);
            if (iy < 0 || iy >= int(p.height)) continue;
            vec4 w[KERNEL];  // this kernel row's taps, fetched once per strip
            for (uint kx = 0u; kx < KERNEL; ++kx) w[kx] = texelFetch(W4, int((ky * KERNEL + kx) * c4_count + c4));
            // Input columns x0 - pad .. x0 + STRIP - 1 + pad of row iy, each fetched once.
            for (uint col = 0u; col < STRIP + KERNEL - 1u; ++col) {
                const int ix = x0 + int(col) - int(p.pad);
                if (ix < 0 || ix >= int(p.width)) continue;
                const vec4 v = texelFetch(In4, (iy * int(p.width) + ix) * int(c4_count) + int(c4));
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
