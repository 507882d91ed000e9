#version 450
#extension GL_GOOGLE_include_directive : require
// space_to_depth: a [C, H, W] image as the tokens of its block x block
// space-to-depth map (params/space_to_depth.h), so that the stride-4 7x7 patch embedding of
// OFF-Net's stage 1 becomes a 2x2 stride-1 conv over 48-channel tokens: a kernel tap then
// covers 12 texels of a token instead of one 4-channel texel (1.6x faster on lavapipe;
// docs/lavapipe-performance.md).
// Layouts: X [C, H*W] floats; Y [blocks_h * blocks_w, token_width] as vec4 texels, value
// (dy*block + dx)*C + c of a token holding channel c of pixel (by*block - pad + dy,
// bx*block - pad + dx): a 3-channel image packs 16 pixels into 48 values, no zero channel.
// Work split: one invocation per output texel (4 consecutive values of a token).
#include "common.glsl"
#include "params/space_to_depth.h"

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) writeonly buffer YBuf { vec4 Y4[]; };
layout(push_constant) uniform Push { SpaceToDepthParams p; };

void main() {
    const uint texels_per_token = p.token_width / 4u, values = p.block * p.block * p.channels;
    const uint plane = p.height * p.width;
    OFFNET_FOR_EACH_INDEX(idx, p.blocks_h * p.blocks_w * texels_per_token) {
        const uint token = idx / texels_per_token, first = (idx % texels_per_token) * 4u;
        const int by = int(token / p.blocks_w) * int(p.block) - int(p.pad);
        const int bx = int(token % p.blocks_w) * int(p.block) - int(p.pad);
        vec4 v = vec4(0.0);
        for (uint i = 0u; i < 4u; ++i) {
            const uint j = first + i, sub = j / p.channels, c = j % p.channels;
            const int iy = by + int(sub / p.block), ix = bx + int(sub % p.block);
            if (j < values && iy >= 0 && iy < int(p.height) && ix >= 0 && ix < int(p.width))
                v[i] = X[c * plane + uint(iy) * p.width + uint(ix)];
        }
        Y4[idx] = v;
    }
}
