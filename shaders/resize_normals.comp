#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// resize_normals: [C, H, W] float32 -> [C, OH, OW] as OpenCV 4.x cv::resize(INTER_LINEAR) on
// float images computes it (the existing resize_bilinear op derives source positions in float32
// in the shader, which moves them by up to ~1e-4 px at 1280 columns and, across the sharp edges
// of a normals map, gives differences up to 2.4e-4: too much for the 1e-5 asked of sn).
// Bindings: 0 X float[C*H*W], 1 table: RGBA32UI texels [OW + OH] (per column sx0, sx1, bits of
// a0, a1; per row sy0, sy1, bits of b0, b1; host/ops/resize_normals.cpp), 2 Y vec4[C*OH*OW/4].
//   h(r) = X[r][sx0] * a0 + X[r][sx1] * a1;  y = h(sy0) * b0 + h(sy1) * b1   (precise)
// One invocation per 4 consecutive outputs of a row (OW % 4 == 0), grid-stride: the row's table
// texel is fetched once for them and they are stored as one vec4 (on lavapipe every store with
// a varying address is a per-lane loop, so 4 outputs per store are ~4x fewer store loops).
#include "common.glsl"
#include "params/resize_normals.h"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
OFFNET_UINT_INPUT(1, Table)
layout(std430, binding = 2) writeonly buffer YBuf { vec4 Y4[]; };
layout(push_constant) uniform Push { ResizeNormalsParams p; };

// Output column ox of rows r0 (= source row sy0) and r1 (sy1), blended with b0, b1.
float resize_one(uint ox, uint r0, uint r1, float b0, float b1) {
    const uvec4 col = OFFNET_FETCH_UVEC4(Table, ox);
    const uint sx0 = col.x, sx1 = col.y;
    const float a0 = uintBitsToFloat(col.z), a1 = uintBitsToFloat(col.w);
    precise float h0 = X[r0 + sx0] * a0 + X[r0 + sx1] * a1;
    precise float h1 = X[r1 + sx0] * a0 + X[r1 + sx1] * a1;
    precise float y = h0 * b0 + h1 * b1;
    return y;
}

void main() {
    const uint quads_per_row = p.out_w / 4u;
    OFFNET_FOR_EACH_INDEX(quad, p.channels * p.out_h * quads_per_row) {
        const uint row = quad / quads_per_row;  // c * OH + oy
        const uint c = row / p.out_h, oy = row % p.out_h;
        const uint ox0 = (quad % quads_per_row) * 4u;
        const uvec4 rt = OFFNET_FETCH_UVEC4(Table, p.out_w + oy);
        const float b0 = uintBitsToFloat(rt.z), b1 = uintBitsToFloat(rt.w);
        const uint plane = c * p.in_w * p.in_h;
        const uint r0 = plane + rt.x * p.in_w, r1 = plane + rt.y * p.in_w;
        Y4[quad] = vec4(resize_one(ox0, r0, r1, b0, b1), resize_one(ox0 + 1u, r0, r1, b0, b1),
                        resize_one(ox0 + 2u, r0, r1, b0, b1), resize_one(ox0 + 3u, r0, r1, b0, b1));
    }
}
