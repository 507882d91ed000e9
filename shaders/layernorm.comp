#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// layernorm: Y[r, c] = (X[r, c] - mean_r) / sqrt(var_r + eps) * gamma[c] + beta[c].
// Layouts: X, Y row-major [rows, cols] (tokens x channels); gamma, beta [cols].
// Work split: one invocation per row; two passes (mean, then centred variance) like PyTorch's
// biased variance, which is more accurate than E[x^2] - E[x]^2.
// Variant layernorm_vec4 (-DVEC4, cols % 4 == 0): X, gamma and beta are read as RGBA32F texel
// buffers and Y written as vec4 (on lavapipe scalar storage-buffer loads with varying addresses
// are per-lane loops; texel fetches take the vectorised sampler path).
#include "common.glsl"
#include "params/layernorm.h"

layout(local_size_x = 64) in;
#ifdef VEC4
OFFNET_VEC4_INPUT(0, X4)      // [rows, cols/4] texels
OFFNET_VEC4_INPUT(1, Gamma4)  // [cols/4] texels
OFFNET_VEC4_INPUT(2, Beta4)   // [cols/4] texels
layout(std430, binding = 3) writeonly buffer YBuf { OFFNET_STORED_VEC4 Y4[]; };  // fp32 or fp16 (common.glsl)
#else
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) readonly buffer GammaBuf { float Gamma[]; };
layout(std430, binding = 2) readonly buffer BetaBuf { float Beta[]; };
layout(std430, binding = 3) writeonly buffer YBuf { float Y[]; };
#endif
layout(push_constant) uniform Push { LayerNormParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(r, p.rows) {
#ifdef VEC4
        const uint c4_count = p.cols / 4u;
        const int base = int(r * c4_count);
        vec4 sum4 = vec4(0.0);
        for (int c4 = 0; c4 < int(c4_count); ++c4) sum4 += OFFNET_FETCH(X4, base + c4);
        const float mean = (sum4.x + sum4.y + sum4.z + sum4.w) / float(p.cols);
        vec4 sq4 = vec4(0.0);
        for (int c4 = 0; c4 < int(c4_count); ++c4) {
            const vec4 d = OFFNET_FETCH(X4, base + c4) - mean;
            sq4 += d * d;
        }
        const float inv_std = 1.0 / sqrt((sq4.x + sq4.y + sq4.z + sq4.w) / float(p.cols) + p.eps);
        for (int c4 = 0; c4 < int(c4_count); ++c4)
            Y4[base + c4] = OFFNET_STORE_VEC4((OFFNET_FETCH(X4, base + c4) - mean) * inv_std * OFFNET_FETCH(Gamma4, c4) +
                                              OFFNET_FETCH(Beta4, c4));
#else
        uint base = r * p.cols;
        float sum = 0.0;
        for (uint c = 0; c < p.cols; ++c) sum += X[base + c];
        float mean = sum / float(p.cols);
        float sq = 0.0;
        for (uint c = 0; c < p.cols; ++c) {
            float d = X[base + c] - mean;
            sq += d * d;
        }
        float inv_std = 1.0 / sqrt(sq / float(p.cols) + p.eps);
        for (uint c = 0; c < p.cols; ++c) Y[base + c] = (X[base + c] - mean) * inv_std * Gamma[c] + Beta[c];
#endif
    }
}
