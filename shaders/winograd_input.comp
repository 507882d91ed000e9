#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// winograd_input: the input transform of Winograd F(m x m, 3x3) (host/ops/conv2d_winograd.cpp);
// F(2x2, 3x3) by default, F(4x4, 3x3) with -DOUT_TILE=4 (variant winograd_input_f43). With
// n = m + 2, tile (ty, tx) is the n x n input patch d at rows m ty - 1 .. m ty + m, columns
// m tx - 1 .. m tx + m (zero outside the image: the conv's padding of 1); V = B^T d B
// (include/winograd_transforms.glsl).
// Layouts: X tokens [H*W, stride4] texels, the input's channels at texels offset4 .. offset4 +
// channels4 (a channel slice of a wider map reads in place: no padded copy); V [tile_rows * tiles_w,
// n^2, Cin/4] vec4: a tile's n^2 transformed positions (row-major) one after another, each a row
// of Cin/4 texels, so position k of every tile is the matrix that GEMM k reads with row stride
// n^2 Cin/4 and offset k Cin/4.
// Work split: one invocation per (tile of this chunk, input texel of 4 channels): n^2 fetches and
// n^2 stores; neighbouring invocations take neighbouring channels (adjacent stores).
#include "common.glsl"
#include "winograd_transforms.glsl"
#include "params/winograd.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, X4)
layout(std430, binding = 1) writeonly buffer VBuf { vec4 V4[]; };
layout(push_constant) uniform Push { WinogradParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(idx, p.tile_rows * p.tiles_w * p.channels4) {
        const uint c4 = idx % p.channels4;
        const uint tile = idx / p.channels4;
        const int y0 = OUT_TILE * int(p.tile_row0 + tile / p.tiles_w) - 1;
        const int x0 = OUT_TILE * int(tile % p.tiles_w) - 1;
        vec4 d[IN_TILE * IN_TILE];
        for (int r = 0; r < IN_TILE; ++r)
            for (int c = 0; c < IN_TILE; ++c) {
                const int y = y0 + r, x = x0 + c;
                const bool inside = y >= 0 && y < int(p.height) && x >= 0 && x < int(p.width);
                d[r * IN_TILE + c] =
                    inside ? OFFNET_FETCH(X4, uint(y * int(p.width) + x) * p.stride4 + p.offset4 + c4) : vec4(0.0);
            }
        vec4 t[IN_TILE * IN_TILE];  // B^T d, column by column
        for (int c = 0; c < IN_TILE; ++c) {
#define IN(k) d[(k) * IN_TILE + c]
#define OUT(k) t[(k) * IN_TILE + c]
            WINOGRAD_BT(OUT, IN)
#undef IN
#undef OUT
        }
        const uint base = tile * uint(IN_TILE * IN_TILE) * p.channels4 + c4;
        for (int r = 0; r < IN_TILE; ++r) {  // (B^T d) B, row by row, straight to V
#define IN(k) t[r * IN_TILE + (k)]
#define OUT(k) V4[base + uint(r * IN_TILE + (k)) * p.channels4]
            WINOGRAD_BT(OUT, IN)
#undef IN
#undef OUT
        }
    }
}
