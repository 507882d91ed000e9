#version 450
#extension GL_GOOGLE_include_directive : require
// resize_normals: [C, H, W] float32 -> [C, OH, OW] as OpenCV 4.x cv::resize(INTER_LINEAR) on
// float images computes it (the existing resize_bilinear op derives source positions in float32
// in the shader, which moves them by up to ~1e-4 px at 1280 columns and, across the sharp edges
// of a normals map, gives differences up to 2.4e-4: too much for the 1e-5 asked of sn).
// Bindings: 0 X float[C*H*W], 1 table: RGBA32UI texels [OW + OH] (per column sx0, sx1, bits of
// a0, a1; per row sy0, sy1, bits of b0, b1; host/ops/resize_normals.cpp), 2 Y float[C*OH*OW].
// The table is read as texels: two vec4 fetches instead of eight scalar storage loads.
//   h(r) = X[r][sx0] * a0 + X[r][sx1] * a1;  y = h(sy0) * b0 + h(sy1) * b1   (precise)
// One invocation per output element (grid-stride).
#include "common.glsl"
#include "params/resize_normals.h"

layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(binding = 1) uniform usamplerBuffer Table;
layout(std430, binding = 2) writeonly buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { ResizeNormalsParams p; };

void main() {
    uint out_plane = p.out_w * p.out_h;
    OFFNET_FOR_EACH_INDEX(idx, p.channels * out_plane) {
        uint c = idx / out_plane, pix = idx % out_plane;
        uint ox = pix % p.out_w, oy = pix / p.out_w;
        const uvec4 col = texelFetch(Table, int(ox)), row = texelFetch(Table, int(p.out_w + oy));
        uint sx0 = col.x, sx1 = col.y;
        float a0 = uintBitsToFloat(col.z), a1 = uintBitsToFloat(col.w);
        uint sy0 = row.x, sy1 = row.y;
        float b0 = uintBitsToFloat(row.z), b1 = uintBitsToFloat(row.w);
        uint plane = c * p.in_w * p.in_h;
        uint r0 = plane + sy0 * p.in_w, r1 = plane + sy1 * p.in_w;
        precise float h0 = X[r0 + sx0] * a0 + X[r0 + sx1] * a1;
        precise float h1 = X[r1 + sx0] * a0 + X[r1 + sx1] * a1;
        precise float y = h0 * b0 + h1 * b1;
        Y[idx] = y;
    }
}
