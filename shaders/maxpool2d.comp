#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// maxpool2d: Y[oy*OW + ox, c] = max over the kernel window (iy = oy*stride - pad + ky, ix likewise,
// taps outside the input skipped: PyTorch's -inf padding) of X[iy*W + ix, c].
// Layouts: X tokens [H*W pixels, in_stride4 texels], channel 0 at texel in_offset4 (a channel
// slice of a wider map, e.g. SNE-RoadSeg's fused stem output inside the level-1 concat buffer);
// Y tokens [OH*OW, channels4] texels, dense. Work split: one invocation per output texel (one
// pixel, four channels). Floor mode with pad < kernel means every window has a tap in the image.
#include "common.glsl"
#include "params/maxpool2d.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, X4)
layout(std430, binding = 1) writeonly buffer YBuf { OFFNET_STORED_VEC4 Y4[]; };
layout(push_constant) uniform Push { MaxPool2dParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(idx, p.out_h * p.out_w * p.channels4) {
        const uint c4 = idx % p.channels4;
        const uint pix = idx / p.channels4;
        const int oy = int(pix / p.out_w), ox = int(pix % p.out_w);
        vec4 best = vec4(-1.0 / 0.0);
        for (uint ky = 0u; ky < p.kernel; ++ky) {
            const int iy = oy * int(p.stride) - int(p.pad) + int(ky);
            if (iy < 0 || iy >= int(p.in_h)) continue;
            for (uint kx = 0u; kx < p.kernel; ++kx) {
                const int ix = ox * int(p.stride) - int(p.pad) + int(kx);
                if (ix < 0 || ix >= int(p.in_w)) continue;
                best = max(best, OFFNET_FETCH(X4, (iy * int(p.in_w) + ix) * int(p.in_stride4) + int(p.in_offset4) + int(c4)));
            }
        }
        Y4[idx] = OFFNET_STORE_VEC4(best);
    }
}
