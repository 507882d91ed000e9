#version 450
#extension GL_GOOGLE_include_directive : require
// linear: Y[M,N] = X[M,K] * WT[K,N] (+ bias[N]) (+ residual R[M,N]) (then ReLU if asked).
// Layouts: all row-major float32. WT is nn.Linear's weight transposed (in x out), the device
// layout of every linear weight. Generic path for any M, N, K (gemm_vec4 takes K, N % 4 == 0).
// Work split: a 16x8 workgroup (128 invocations, the most Vulkan guarantees) computes a 64x64 tile
// of Y; invocation (tx, ty) owns the 8x4 elements at rows tile_row + ty + 8*i, columns
// tile_col + tx + 16*j (strided, so neighbouring
// invocations touch neighbouring addresses). K is walked in steps of 16 through shared memory
// (2 x 16 x 64 floats = 8 KiB, well under any device's limit). Out-of-range rows, columns and
// k values are zero-filled, so every M, N, K works.
#include "common.glsl"
#include "params/linear.h"

layout(local_size_x = 16, local_size_y = 8) in;
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) readonly buffer WBuf { float W[]; };
layout(std430, binding = 2) readonly buffer BiasBuf { float Bias[]; };
layout(std430, binding = 3) readonly buffer ResBuf { float Res[]; };
layout(std430, binding = 4) writeonly buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { LinearParams p; };

const uint TILE = 64;
const uint TK = 16;
shared float tile_x[TK][TILE];
shared float tile_w[TK][TILE];

void main() {
    uint tx = gl_LocalInvocationID.x;
    uint ty = gl_LocalInvocationID.y;
    uint tid = ty * 16 + tx;
    uint row0 = gl_WorkGroupID.y * TILE;
    uint col0 = gl_WorkGroupID.x * TILE;

    float acc[8][4];
    for (uint i = 0; i < 8; ++i)
        for (uint j = 0; j < 4; ++j) acc[i][j] = 0.0;

    for (uint k0 = 0; k0 < p.K; k0 += TK) {
        // 64 x 16 values of X and of W per step: 8 of each per invocation.
        for (uint e = tid; e < TILE * TK; e += 128) {
            uint r = e / TK;
            uint kk = e % TK;
            uint gk = k0 + kk;
            uint gr = row0 + r;
            uint gc = col0 + r;
            tile_x[kk][r] = (gr < p.M && gk < p.K) ? X[gr * p.K + gk] : 0.0;
            tile_w[kk][r] = (gc < p.N && gk < p.K) ? W[gk * p.N + gc] : 0.0;
        }
        barrier();
        for (uint kk = 0; kk < TK; ++kk) {
            float a[8];
            float b[4];
            for (uint i = 0; i < 8; ++i) a[i] = tile_x[kk][ty + 8 * i];
            for (uint j = 0; j < 4; ++j) b[j] = tile_w[kk][tx + 16 * j];
            for (uint i = 0; i < 8; ++i)
                for (uint j = 0; j < 4; ++j) acc[i][j] += a[i] * b[j];
        }
        barrier();
    }

    for (uint i = 0; i < 8; ++i) {
        uint r = row0 + ty + 8 * i;
        if (r >= p.M) continue;
        for (uint j = 0; j < 4; ++j) {
            uint c = col0 + tx + 16 * j;
            if (c >= p.N) continue;
            float v = acc[i][j];
            if ((p.flags & LINEAR_HAS_BIAS) != 0u) v += Bias[c];
            if ((p.flags & LINEAR_HAS_RESIDUAL) != 0u) v += Res[r * p.N + c];
            if ((p.flags & LINEAR_RELU) != 0u) v = max(v, 0.0);
            Y[r * p.N + c] = v;
        }
    }
}
