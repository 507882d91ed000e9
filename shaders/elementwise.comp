#version 450
#extension GL_GOOGLE_include_directive : require
// elementwise: Y[i] = op(A[i], B[i]) for i < n; op fixed by specialization constant 0
// (ELEMENTWISE_ADD, _MUL, _SIGMOID, _GELU, _RELU; the unary ops ignore B).
// Layouts: flat float32 arrays. Work split: one invocation per element (grid-stride loop past 65535 groups).
#include "common.glsl"
#include "gelu.glsl"
#include "params/elementwise.h"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(constant_id = 0) const uint OP = ELEMENTWISE_ADD;
layout(std430, binding = 0) readonly buffer ABuf { float A[]; };
layout(std430, binding = 1) readonly buffer BBuf { float B[]; };
layout(std430, binding = 2) writeonly buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { ElementwiseParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(i, p.n) {
        float a = A[i];
        float y;
        if (OP == ELEMENTWISE_ADD) y = a + B[i];
        else if (OP == ELEMENTWISE_MUL) y = a * B[i];
        else if (OP == ELEMENTWISE_SIGMOID) y = 1.0 / (1.0 + exp(-a));
        else if (OP == ELEMENTWISE_GELU) y = gelu(a);
        else y = max(a, 0.0);
        Y[i] = y;
    }
}
