#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// winograd_input: the input transform of Winograd F(m x m, 3x3) (host/ops/conv2d_winograd.cpp);
// F(2x2, 3x3) by default, F(4x4, 3x3) with -DOUT_TILE=4 (variant winograd_input_f43). With
// n = m + 2, tile (ty, tx) is the n x n input patch d at rows m ty - 1 .. m ty + m, columns
// m tx - 1 .. m tx + m (zero outside the image: the conv's padding of 1); V = B^T d B
// (include/winograd_transforms.glsl).
// The conv's input d is the stored map X, or (-DUPSAMPLE2, variant winograd_input_up2) its x2
// bilinear align_corners upsampling, or (-DUNPOOL2, winograd_input_unpool2) its x2 max-unpooling,
// computed per tap as conv2d_vec4_up2 / _unpool2 do (gemm_vec4.comp), so the transformed map is
// never stored; height x width is then the size the conv sees, src_h x src_w X's.
// Layouts: X tokens [H*W, stride4] texels (H*W = src_h*src_w for the transformed inputs), the
// input's channels at texels offset4 .. offset4 + channels4 (a channel slice of a wider map reads
// in place: no padded copy); V [tile_rows * tiles_w, n^2, Cin/4] vec4: a tile's n^2 transformed
// positions (row-major) one after another, each a row of Cin/4 texels, so position k of every
// tile is the matrix that GEMM k reads with row stride n^2 Cin/4 and offset k Cin/4.
// Work split: one invocation per (tile of this chunk, input texel of 4 channels): n^2 fetches and
// n^2 stores; neighbouring invocations take neighbouring channels (adjacent stores).
#include "common.glsl"
#include "winograd_transforms.glsl"
#include "params/winograd.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, X4)
layout(std430, binding = 1) writeonly buffer VBuf { vec4 V4[]; };
#ifdef UNPOOL2
OFFNET_UINT_INPUT(2, Idx)  // [src_h*src_w, Cin/4] packed 2-bit window offsets (maxpool2x2_indices)
#endif
layout(push_constant) uniform Push { WinogradParams p; };

// Channels 4 c4 .. 4 c4 + 3 of the conv's input at (y, x), inside the map it sees.
vec4 input_texel(int y, int x, uint c4) {
#if defined(UPSAMPLE2)
    // PyTorch's upsample_bilinear2d (align_corners=True), bit for bit as conv2d_vec4_up2: s = ratio
    // * t in float32, i0 = floor(s), i1 = min(i0 + 1, n - 1), lambda = s - i0; `precise`: no FMAs.
    precise const float sy = p.ratio_y * float(y), sx = p.ratio_x * float(x);
    const int y0 = int(sy), x0 = int(sx);
    precise const float ly = sy - float(y0), lx = sx - float(x0);
    const int y1 = min(y0 + 1, int(p.src_h) - 1), x1 = min(x0 + 1, int(p.src_w) - 1);
    const uint r0 = uint(y0) * p.src_w, r1 = uint(y1) * p.src_w;
#define AT(ROW, COL) OFFNET_FETCH(X4, (ROW + uint(COL)) * p.stride4 + p.offset4 + c4)
    precise vec4 top = (1.0 - lx) * AT(r0, x0) + lx * AT(r0, x1);
    precise vec4 bottom = (1.0 - lx) * AT(r1, x0) + lx * AT(r1, x1);
#undef AT
    precise vec4 v = (1.0 - ly) * top + ly * bottom;
    return v;
#elif defined(UNPOOL2)
    // Tap (y, x) holds pooled pixel (y/2, x/2) in the channels whose saved offset is (y&1)*2 +
    // (x&1), zero elsewhere (and past the pooled size: unpool5's odd last row and column).
    if ((y >> 1) >= int(p.src_h) || (x >> 1) >= int(p.src_w)) return vec4(0.0);
    const uint pix = uint(y >> 1) * p.src_w + uint(x >> 1);
    const uint o = OFFNET_FETCH_UINT(Idx, pix * p.channels4 + c4);
    const uint want = uint(((y & 1) << 1) | (x & 1));
    const bvec4 hit = equal(uvec4(o, o >> 2u, o >> 4u, o >> 6u) & uvec4(3u), uvec4(want));
    return mix(vec4(0.0), OFFNET_FETCH(X4, pix * p.stride4 + p.offset4 + c4), hit);
#else
    return OFFNET_FETCH(X4, uint(y * int(p.width) + x) * p.stride4 + p.offset4 + c4);
#endif
}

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
                d[r * IN_TILE + c] = inside ? input_texel(y, x, c4) : vec4(0.0);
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
