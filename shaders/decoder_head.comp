#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// decoder_head: the end of OFF-Net's folded decoder in one pass (model/offnet/gpu_network.cpp):
//   z[p] = relu(((Z1[p] + up(L2)[p]) + up(L3)[p]) + up(L4)[p]),  Logits[p] = z[p] P + bias
// with up = bilinear upsampling, align_corners = False (as resize_bilinear.comp), so the 256-wide
// z is never stored (before: written once and read-modified-written by three resizes, then read
// by the prediction GEMM).
// Layouts: Z1 [h*w, C]; L_i [h_i*w_i, C] tokens; P [C, 4] (classes in columns, unused ones
// zero); bias [4]; Logits [h*w, 4]. Every input is an RGBA32F texel buffer.
// Work split: one invocation per output pixel; its 3 x 4 bilinear taps and weights are computed
// once, then it walks the C/4 channel texels accumulating the 4 logits.
#include "common.glsl"
#include "params/decoder_head.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, Z14)    // [h*w, C/4]
OFFNET_VEC4_INPUT(1, L24)    // [h2*w2, C/4]
OFFNET_VEC4_INPUT(2, L34)    // [h3*w3, C/4]
OFFNET_VEC4_INPUT(3, L44)    // [h4*w4, C/4]
OFFNET_VEC4_INPUT(4, P4)     // [C, 1]: row k = the 4 class weights of channel k
OFFNET_VEC4_INPUT(5, Bias4)  // [1]
layout(std430, binding = 6) writeonly buffer LogitsBuf { vec4 Logits4[]; };
layout(push_constant) uniform Push { DecoderHeadParams p; };

// Texel offsets (times C/4) of the 4 neighbours and the bilinear weights of output pixel
// (oy, ox) in an in_h x in_w map: the formula of resize_bilinear.comp.
struct Taps {
    uint t00, t01, t10, t11;
    float wx0, wx1, wy0, wy1;  // column and row weights
};
Taps taps_of(uint oy, uint ox, uint in_h, uint in_w, uint c4_count) {
    const float sy = max((float(oy) + 0.5) * (float(in_h) / float(p.height)) - 0.5, 0.0);
    const float sx = max((float(ox) + 0.5) * (float(in_w) / float(p.width)) - 0.5, 0.0);
    const uint y0 = min(uint(sy), in_h - 1u), x0 = min(uint(sx), in_w - 1u);
    const uint y1 = min(y0 + 1u, in_h - 1u), x1 = min(x0 + 1u, in_w - 1u);
    const float ly = sy - float(y0), lx = sx - float(x0);
    Taps t;
    t.t00 = (y0 * in_w + x0) * c4_count;
    t.t01 = (y0 * in_w + x1) * c4_count;
    t.t10 = (y1 * in_w + x0) * c4_count;
    t.t11 = (y1 * in_w + x1) * c4_count;
    t.wx0 = 1.0 - lx;
    t.wx1 = lx;
    t.wy0 = 1.0 - ly;
    t.wy1 = ly;
    return t;
}

// Grouped as resize_bilinear.comp: (1-ly)((1-lx) v00 + lx v01) + ly((1-lx) v10 + lx v11).
#define UPSAMPLE(MAP, T, C4)                                                                         \
    (T.wy0 * (T.wx0 * OFFNET_FETCH(MAP, T.t00 + C4) + T.wx1 * OFFNET_FETCH(MAP, T.t01 + C4)) + \
     T.wy1 * (T.wx0 * OFFNET_FETCH(MAP, T.t10 + C4) + T.wx1 * OFFNET_FETCH(MAP, T.t11 + C4)))

void main() {
    const uint c4_count = p.channels / 4u;
    OFFNET_FOR_EACH_INDEX(pix, p.height * p.width) {
        const uint oy = pix / p.width, ox = pix % p.width;
        const Taps t2 = taps_of(oy, ox, p.low_h[0], p.low_w[0], c4_count);
        const Taps t3 = taps_of(oy, ox, p.low_h[1], p.low_w[1], c4_count);
        const Taps t4 = taps_of(oy, ox, p.low_h[2], p.low_w[2], c4_count);
        vec4 logits = OFFNET_FETCH(Bias4, 0);
        vec4 dot_sum = vec4(0.0);  // the z P product, summed channel by channel
        for (uint c4 = 0u; c4 < c4_count; ++c4) {
            vec4 z = OFFNET_FETCH(Z14, pix * c4_count + c4);
            z += UPSAMPLE(L24, t2, c4);
            z += UPSAMPLE(L34, t3, c4);
            z += UPSAMPLE(L44, t4, c4);
            z = max(z, vec4(0.0));
            const int k = int(c4 * 4u);
            dot_sum += z.x * OFFNET_FETCH(P4, k) + z.y * OFFNET_FETCH(P4, k + 1) + z.z * OFFNET_FETCH(P4, k + 2) +
                       z.w * OFFNET_FETCH(P4, k + 3);
        }
        Logits4[pix] = dot_sum + logits;
    }
}
