#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// prepare_rgb: uint8 HWC (3 bytes per pixel, packed little-endian 4 per uint) -> bilinear resize
// reproducing OpenCV 4.x cv::resize(INTER_LINEAR) on CV_8UC3 bit for bit -> / 255 (correctly
// rounded: portable_div) -> [3, H, W].
// Bindings: 0 src uint[ceil(in_h * in_w * 3 / 4)], 1 table: RGBA32UI texels [out_w + out_h]
// (per output column: sx0, sx1, a0, a1; then per output row: sy0, sy1, b0, b1; 11-bit weights,
// rows and columns already clamped; all non-negative), 2 out float[3 * out_h * out_w].
// The table is read as texels: two vec4 fetches instead of eight scalar storage loads.
// Per element: horizontal pass (int) h = S[sx0] * a0 + S[sx1] * a1 on rows sy0 and sy1; vertical
// pass as OpenCV's SIMD VResizeLinearVec_32s8u (which also covers the row tails in 4.6):
//   v = ((((h0 >> 4) * b0) >> 16) + (((h1 >> 4) * b1) >> 16) + 2) >> 2, saturated to [0, 255].
// One invocation per output element (grid-stride).
#include "common.glsl"
#include "params/prepare_rgb.h"
#include "portable_math.glsl"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer Src { uint src[]; };
OFFNET_UINT_INPUT(1, Table)
layout(std430, binding = 2) writeonly buffer Out { float dst[]; };
layout(push_constant) uniform Push { PrepareRgbParams p; };

int byte_at(uint i) { return int((src[i >> 2u] >> (8u * (i & 3u))) & 0xFFu); }

int hpass(int sy, int sx0, int sx1, int a0, int a1, uint c) {
    uint row = uint(sy) * p.in_w;
    return byte_at((row + uint(sx0)) * 3u + c) * a0 + byte_at((row + uint(sx1)) * 3u + c) * a1;
}

void main() {
    uint plane = p.out_w * p.out_h;
    OFFNET_FOR_EACH_INDEX(idx, 3u * plane) {
        uint c = idx / plane;
        uint pix = idx % plane;
        uint ox = pix % p.out_w, oy = pix / p.out_w;
        uint sc = (p.flags & PREPARE_RGB_BGR) != 0u ? 2u - c : c;
        const ivec4 cx = ivec4(OFFNET_FETCH_UVEC4(Table, ox));
        const ivec4 cy = ivec4(OFFNET_FETCH_UVEC4(Table, p.out_w + oy));
        int h0 = hpass(cy.x, cx.x, cx.y, cx.z, cx.w, sc);
        int h1 = hpass(cy.y, cx.x, cx.y, cx.z, cx.w, sc);
        int v = ((((h0 >> 4) * cy.z) >> 16) + (((h1 >> 4) * cy.w) >> 16) + 2) >> 2;
        v = clamp(v, 0, 255);
        // Correctly rounded, as OpenCV's: the spec allows a driver's division 2.5 ULP.
        const float f = portable_div(float(v), 255.0);
        dst[idx] = f;
    }
}
