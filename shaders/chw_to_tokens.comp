#version 450
#extension GL_GOOGLE_include_directive : require
// chw_to_tokens: Y[p, c] = X[c, p] for c < C, 0 for C <= c < C_out (pixels p = y*W + x).
// Lets a 3-channel image enter the vec4 implicit-GEMM convolution as 4 channels.
// Layouts: X [C, H*W], Y [H*W, C_out]. Work split: one invocation per output element.
#include "common.glsl"
#include "params/chw_to_tokens.h"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) writeonly buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { ChwToTokensParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(idx, p.pixels * p.channels_out) {
        const uint c = idx % p.channels_out;
        const uint pix = idx / p.channels_out;
        Y[idx] = c < p.channels ? X[c * p.pixels + pix] : 0.0;
    }
}
