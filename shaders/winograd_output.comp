#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// winograd_output: the output transform of Winograd F(m x m, 3x3) with the conv's epilogue
// (host/ops/conv2d_winograd.cpp); F(2x2, 3x3) by default, F(4x4, 3x3) with -DOUT_TILE=4 (variant
// winograd_output_f43). For tile (ty, tx), M is the n x n of GEMM results (one per transformed
// position, n = m + 2); the m x m outputs at rows m ty .., columns m tx .. are Y = A^T M A
// (include/winograd_transforms.glsl), then, per output, the epilogue of the implicit GEMM
// (gemm_vec4.comp): + bias + residual, ReLU, + post_add, halved (flags). Outputs past the image's
// last row or column are not stored (sizes that are not multiples of m).
// Layouts: M [tile_rows * tiles_w, n^2, Cout/4] texels (the GEMMs' output); bias [Cout/4];
// residual and post_add dense tokens [H*W, Cout/4], indexed by the global pixel; Y tokens
// [H*W, stride4] at texel offset4 of each pixel, bound from texel y_texel0 (0, or where the whole
// map is past one storage binding, an aligned texel at or before this chunk's first output).
// Work split: one invocation per (tile of this chunk, output texel of 4 channels): n^2 fetches,
// up to m^2 stores.
#include "common.glsl"
#include "winograd_transforms.glsl"
#include "params/linear.h"
#include "params/winograd.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, M4)
OFFNET_VEC4_INPUT(1, Bias4)
OFFNET_VEC4_INPUT(2, Res4)
OFFNET_VEC4_INPUT(3, Post4)
layout(std430, binding = 4) writeonly buffer YBuf { OFFNET_STORED_VEC4 Y4[]; };  // fp32 or fp16 (common.glsl)
layout(push_constant) uniform Push { WinogradParams p; };
// The epilogue's flags as a specialization constant (as gemm_vec4.comp: fetches compiled out).
layout(constant_id = 0) const uint FLAGS = 0u;

void main() {
    OFFNET_FOR_EACH_INDEX(idx, p.tile_rows * p.tiles_w * p.channels4) {
        const uint c4 = idx % p.channels4;
        const uint tile = idx / p.channels4;
        const uint ty = p.tile_row0 + tile / p.tiles_w, tx = tile % p.tiles_w;
        const uint base = tile * uint(IN_TILE * IN_TILE) * p.channels4 + c4;
        vec4 m[IN_TILE * IN_TILE];
        for (int k = 0; k < IN_TILE * IN_TILE; ++k) m[k] = OFFNET_FETCH(M4, base + uint(k) * p.channels4);
        vec4 t[OUT_TILE * IN_TILE];  // A^T M, column by column
        for (int c = 0; c < IN_TILE; ++c) {
#define IN(k) m[(k) * IN_TILE + c]
#define OUT(k) t[(k) * IN_TILE + c]
            WINOGRAD_AT(OUT, IN)
#undef IN
#undef OUT
        }
        vec4 bias = vec4(0.0);
        if ((FLAGS & LINEAR_HAS_BIAS) != 0u) bias = OFFNET_FETCH(Bias4, c4);
        for (int i = 0; i < OUT_TILE; ++i) {
            vec4 row[OUT_TILE];  // (A^T M) A, row i
#define IN(k) t[i * IN_TILE + (k)]
#define OUT(k) row[k]
            WINOGRAD_AT(OUT, IN)
#undef IN
#undef OUT
            for (int j = 0; j < OUT_TILE; ++j) {
                const uint y = uint(OUT_TILE) * ty + uint(i), x = uint(OUT_TILE) * tx + uint(j);
                if (y >= p.height || x >= p.width) continue;
                vec4 v = row[j] + bias;
                const uint pixel = y * p.width + x;
                if ((FLAGS & LINEAR_HAS_RESIDUAL) != 0u) v += OFFNET_FETCH(Res4, pixel * p.channels4 + c4);
                if ((FLAGS & LINEAR_RELU) != 0u) v = max(v, vec4(0.0));
                if ((FLAGS & LINEAR_POST_ADD) != 0u) v += OFFNET_FETCH(Post4, pixel * p.channels4 + c4);
                if ((FLAGS & LINEAR_POST_HALF) != 0u) v *= 0.5;
                Y4[pixel * p.stride4 + p.offset4 + c4 - p.y_texel0] = OFFNET_STORE_VEC4(v);
            }
        }
    }
}
