#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// dwconv_vec4: depthwise KxK convolution (stride 1, zero padding), + bias, optional exact GELU,
// on token maps: Out[p, c] = gelu(bias[c] + sum_{ky,kx} In[p + (ky-pad, kx-pad), c] * W[ky,kx,c]).
// Layouts: In and Out tokens [H*W, C] (channel fastest), C a multiple of 4; W in the device
// layout [(ky, kx), C] (ref::dwconv_weight_to_taps); bias [C].
// In, W and bias are read as RGBA32F texel buffers (vectorised sampler path on lavapipe).
// Work split: one invocation per (strip of STRIP pixels along x, group of 4 channels), channels
// fastest; a strip fetches each input texel of its window once.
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
                    if (col >= i && col - i < KERNEL) acc[i] += v * w[col - i];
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
