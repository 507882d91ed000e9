#version 450
#extension GL_GOOGLE_include_directive : require
// softmax: Y[r, c] = exp(X[r, c] - max_r) / sum_c exp(X[r, c] - max_r), per row.
// Layouts: row-major [rows, cols]. Work split: one invocation per row (max, sum, write passes).
#include "common.glsl"
#include "params/softmax.h"

layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) writeonly buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { SoftmaxParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(r, p.rows) {
        uint base = r * p.cols;
        float m = X[base];
        for (uint c = 1; c < p.cols; ++c) m = max(m, X[base + c]);
        float sum = 0.0;
        for (uint c = 0; c < p.cols; ++c) sum += exp(X[base + c] - m);
        float inv = 1.0 / sum;
        for (uint c = 0; c < p.cols; ++c) Y[base + c] = exp(X[base + c] - m) * inv;
    }
}
