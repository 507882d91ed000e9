#version 450
#extension GL_GOOGLE_include_directive : require
// dwconv_vec4: depthwise KxK convolution (stride 1, zero padding), + bias, optional exact GELU,
// on token maps: Out[p, c] = gelu(bias[c] + sum_{ky,kx} In[p + (ky-pad, kx-pad), c] * W[ky,kx,c]).
// Layouts: In and Out tokens [H*W, C] (channel fastest), C a multiple of 4; W in the device
// layout [(ky, kx), C] (ref::dwconv_weight_to_taps); bias [C].
// In and W are read as RGBA32F texel buffers (vectorised sampler path on lavapipe).
// Work split: one invocation per (pixel, group of 4 channels), channels fastest.
#include "common.glsl"
#include "gelu.glsl"
#include "params/dwconv_vec4.h"

layout(local_size_x = 64) in;
layout(binding = 0) uniform samplerBuffer In4;  // [H*W, C/4] texels
layout(binding = 1) uniform samplerBuffer W4;   // [K*K, C/4] texels
layout(std430, binding = 2) readonly buffer BiasBuf { vec4 Bias4[]; };
layout(std430, binding = 3) writeonly buffer OutBuf { vec4 Out4[]; };
layout(push_constant) uniform Push { DwConvVec4Params p; };

void main() {
    const uint c4_count = p.channels / 4u;
    OFFNET_FOR_EACH_INDEX(idx, p.height * p.width * c4_count) {
        const uint c4 = idx % c4_count;
        const uint pix = idx / c4_count;
        const int y = int(pix / p.width), x = int(pix % p.width);
        vec4 acc = Bias4[c4];
        for (uint ky = 0u; ky < p.kernel; ++ky) {
            const int iy = y + int(ky) - int(p.pad);
            if (iy < 0 || iy >= int(p.height)) continue;
            for (uint kx = 0u; kx < p.kernel; ++kx) {
                const int ix = x + int(kx) - int(p.pad);
                if (ix < 0 || ix >= int(p.width)) continue;
                acc += texelFetch(In4, (iy * int(p.width) + ix) * int(c4_count) + int(c4)) *
                       texelFetch(W4, int((ky * p.kernel + kx) * c4_count + c4));
            }
        }
        if ((p.flags & DWCONV_GELU) != 0u) acc = vec4(gelu(acc.x), gelu(acc.y), gelu(acc.z), gelu(acc.w));
        Out4[idx] = acc;
    }
}
