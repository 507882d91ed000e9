#version 450
#extension GL_GOOGLE_include_directive : require
// attention (fused, flash-style): O = softmax(Q K^T * scale) V per head, without ever storing
// the N x M score matrix: an online softmax over key tiles keeps a running max and sum.
// Layouts: Q [N, C] row-major; KV [M, 2C] (K in columns [0, C), V in [C, 2C)); O [N, C];
// head h uses channels [h*D, (h+1)*D), D = C / heads = specialization constant 0 (HEAD_DIM,
// a multiple of 4). Q and KV are read as RGBA32F texel buffers (vectorised sampler path on
// lavapipe; cached reads on GPUs); no shared memory, so no assumption on its size.
// Work split: one invocation per (query row, head); invocations run along the queries of one
// head, so all lanes fetch the same K/V texels (a broadcast). q and the D accumulators live in
// vec4 registers; scores of a tile of KEY_TILE keys are computed first, then the running
// max/sum are rescaled once per tile.
#include "common.glsl"
#include "params/attention.h"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint HEAD_DIM = 64;
layout(binding = 0) uniform samplerBuffer Q4;   // [N, C/4] texels
layout(binding = 1) uniform samplerBuffer KV4;  // [M, 2C/4] texels
layout(std430, binding = 2) writeonly buffer OBuf { vec4 O4[]; };
layout(push_constant) uniform Push { AttentionParams p; };

const uint D4 = HEAD_DIM / 4u;
const uint KEY_TILE = 16u;

void main() {
    const uint c4 = p.channels / 4u;
    OFFNET_FOR_EACH_INDEX(item, p.num_queries * p.heads) {
        const uint head = item / p.num_queries;
        const uint n = item % p.num_queries;
        const uint h4 = head * D4;
        vec4 q[D4];
        vec4 acc[D4];
        for (uint j = 0u; j < D4; ++j) {
            q[j] = texelFetch(Q4, int(n * c4 + h4 + j)) * p.scale;
            acc[j] = vec4(0.0);
        }
        float running_max = -3.0e38;  // finite: no reliance on inf arithmetic in the driver
        float running_sum = 0.0;
        for (uint m0 = 0u; m0 < p.num_keys; m0 += KEY_TILE) {
            const uint tile_len = min(KEY_TILE, p.num_keys - m0);
            float s[KEY_TILE];
            float tile_max = -3.0e38;
            for (uint t = 0u; t < KEY_TILE; ++t) {
                if (t >= tile_len) break;
                const uint krow = (m0 + t) * 2u * c4 + h4;
                vec4 d = vec4(0.0);
                for (uint j = 0u; j < D4; ++j) d += q[j] * texelFetch(KV4, int(krow + j));
                s[t] = d.x + d.y + d.z + d.w;
                tile_max = max(tile_max, s[t]);
            }
            const float new_max = max(running_max, tile_max);
            const float correction = exp(running_max - new_max);
            running_sum *= correction;
            for (uint j = 0u; j < D4; ++j) acc[j] *= correction;
            for (uint t = 0u; t < KEY_TILE; ++t) {
                if (t >= tile_len) break;
                const float w = exp(s[t] - new_max);
                running_sum += w;
                const uint vrow = (m0 + t) * 2u * c4 + c4 + h4;
                for (uint j = 0u; j < D4; ++j) acc[j] += w * texelFetch(KV4, int(vrow + j));
            }
            running_max = new_max;
        }
        const float inv = 1.0 / running_sum;
        for (uint j = 0u; j < D4; ++j) O4[n * c4 + h4 + j] = acc[j] * inv;
    }
}
