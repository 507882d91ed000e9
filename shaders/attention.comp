#version 450
#extension GL_GOOGLE_include_directive : require
// attention (fused, flash-style): O = softmax(Q K^T * scale) V per head, without ever storing
// the N x M score matrix. Online softmax over key tiles keeps a running max and sum.
// Layouts: Q [N, C] row-major; KV [M, 2C] (K in columns [0, C), V in [C, 2C)); O [N, C];
// head h uses channels [h*D, (h+1)*D), D = C / heads = specialization constant 0 (HEAD_DIM).
// Work split: workgroup (x, y) = 64 queries x head y; each invocation owns one query row of one
// head (its q and accumulators in registers). Keys are streamed through shared memory in tiles of
// KEY_TILE (2 x 32 x D floats = 16 KiB at D = 64).
#include "common.glsl"
#include "params/attention.h"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint HEAD_DIM = 64;
layout(std430, binding = 0) readonly buffer QBuf { float Q[]; };
layout(std430, binding = 1) readonly buffer KVBuf { float KV[]; };
layout(std430, binding = 2) writeonly buffer OBuf { float O[]; };
layout(push_constant) uniform Push { AttentionParams p; };

const uint KEY_TILE = 32;
shared float tile_k[KEY_TILE * HEAD_DIM];
shared float tile_v[KEY_TILE * HEAD_DIM];

void main() {
    uint n = gl_GlobalInvocationID.x;
    uint head = gl_WorkGroupID.y;
    uint lid = gl_LocalInvocationID.x;
    bool has_query = n < p.num_queries;
    uint hoff = head * HEAD_DIM;

    float q[HEAD_DIM];
    float acc[HEAD_DIM];
    for (uint j = 0; j < HEAD_DIM; ++j) {
        q[j] = has_query ? Q[n * p.channels + hoff + j] * p.scale : 0.0;
        acc[j] = 0.0;
    }
    float running_max = -3.0e38;  // finite: no reliance on inf arithmetic in the driver
    float running_sum = 0.0;

    for (uint m0 = 0; m0 < p.num_keys; m0 += KEY_TILE) {
        uint tile_len = min(KEY_TILE, p.num_keys - m0);
        for (uint e = lid; e < KEY_TILE * HEAD_DIM; e += 64) {
            uint kk = e / HEAD_DIM;
            uint j = e % HEAD_DIM;
            bool ok = kk < tile_len;
            uint row = (m0 + kk) * 2u * p.channels;
            tile_k[e] = ok ? KV[row + hoff + j] : 0.0;
            tile_v[e] = ok ? KV[row + p.channels + hoff + j] : 0.0;
        }
        barrier();
        if (has_query) {
            float s[KEY_TILE];
            float tile_max = -3.0e38;
            for (uint kk = 0; kk < tile_len; ++kk) {
                float d = 0.0;
                for (uint j = 0; j < HEAD_DIM; ++j) d += q[j] * tile_k[kk * HEAD_DIM + j];
                s[kk] = d;
                tile_max = max(tile_max, d);
            }
            float new_max = max(running_max, tile_max);
            float correction = exp(running_max - new_max);
            running_sum *= correction;
            for (uint j = 0; j < HEAD_DIM; ++j) acc[j] *= correction;
            for (uint kk = 0; kk < tile_len; ++kk) {
                float w = exp(s[kk] - new_max);
                running_sum += w;
                for (uint j = 0; j < HEAD_DIM; ++j) acc[j] += w * tile_v[kk * HEAD_DIM + j];
            }
            running_max = new_max;
        }
        barrier();
    }
    if (!has_query) return;
    float inv = 1.0 / running_sum;
    for (uint j = 0; j < HEAD_DIM; ++j) O[n * p.channels + hoff + j] = acc[j] * inv;
}
