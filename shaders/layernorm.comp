#version 450
#extension GL_GOOGLE_include_directive : require
// layernorm: Y[r, c] = (X[r, c] - mean_r) / sqrt(var_r + eps) * gamma[c] + beta[c].
// Layouts: X, Y row-major [rows, cols] (tokens x channels); gamma, beta [cols].
// Work split: one invocation per row; two passes (mean, then centred variance) like PyTorch's
// biased variance, which is more accurate than E[x^2] - E[x]^2.
#include "common.glsl"
#include "params/layernorm.h"

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) readonly buffer GammaBuf { float Gamma[]; };
layout(std430, binding = 2) readonly buffer BetaBuf { float Beta[]; };
layout(std430, binding = 3) writeonly buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { LayerNormParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(r, p.rows) {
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
    }
}
