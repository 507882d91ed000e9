#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// maxpool2x2_indices: FuseNet's MaxPool2d(2, 2, return_indices=True), compact. For output pixel
// (oy, ox) and channel c: Y = max of X over the window (2oy + dy, 2ox + dx), visited row-major
// (0,0), (0,1), (1,0), (1,1); a value replaces the running maximum only if strictly greater, so
// the first maximum wins (PyTorch's rule; all-zero windows after ReLU pick (0,0)). Offset = dy*2 + dx.
// (PyTorch also lets a NaN win; inputs here are finite.)
// Layouts: X tokens [in_h*in_w, C/4] texels; Y tokens [out_h*out_w, C/4] vec4; Idx [out_h*out_w,
// C/4] uint, channel j of the texel at bits 2j..2j+1 (what conv2d_vec4_unpool2 reads back).
// Work split: one invocation per output texel (one pixel, four channels).
#include "common.glsl"
#include "params/maxpool2x2_indices.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, X4)
layout(std430, binding = 1) writeonly buffer YBuf { vec4 Y4[]; };
layout(std430, binding = 2) writeonly buffer IdxBuf { uint Idx[]; };
layout(push_constant) uniform Push { MaxPool2x2IndicesParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(idx, p.out_h * p.out_w * p.channels4) {
        const uint c4 = idx % p.channels4;
        const uint pix = idx / p.channels4;
        const uint oy = pix / p.out_w, ox = pix % p.out_w;
        vec4 best = OFFNET_FETCH(X4, ((2u * oy) * p.in_w + 2u * ox) * p.channels4 + c4);
        uvec4 offset = uvec4(0u);
        for (uint k = 1u; k < 4u; ++k) {
            const uint dy = k >> 1u, dx = k & 1u;
            const vec4 v = OFFNET_FETCH(X4, ((2u * oy + dy) * p.in_w + 2u * ox + dx) * p.channels4 + c4);
            const bvec4 greater = greaterThan(v, best);
            best = mix(best, v, greater);
            offset = mix(offset, uvec4(k), greater);
        }
        Y4[idx] = best;
        Idx[idx] = offset.x | (offset.y << 2u) | (offset.z << 4u) | (offset.w << 6u);
    }
}
