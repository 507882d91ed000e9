#version 450
#extension GL_GOOGLE_include_directive : require
// cam_fusion (OFF-Net cross-attention fusion, per element): a = sigmoid(F), X1 = a*X + X,
// Y1 = (1 - a)*Y + Y. Writes C1 = X1 (feature c1) and S = X1 + Y1 (input of stage 2).
// Layouts: flat [N1 * 64] token arrays. Work split: one invocation per element.
#include "common.glsl"
#include "params/cam_fusion.h"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) readonly buffer YBuf { float Yin[]; };
layout(std430, binding = 2) readonly buffer FBuf { float F[]; };
layout(std430, binding = 3) writeonly buffer C1Buf { float C1[]; };
layout(std430, binding = 4) writeonly buffer SBuf { float S[]; };
layout(push_constant) uniform Push { CamFusionParams p; };

void main() {
    OFFNET_FOR_EACH_INDEX(i, p.n) {
        float a = 1.0 / (1.0 + exp(-F[i]));
        float x1 = a * X[i] + X[i];
        float y1 = (1.0 - a) * Yin[i] + Yin[i];
        C1[i] = x1;
        S[i] = x1 + y1;
    }
}
