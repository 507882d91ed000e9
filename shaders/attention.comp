#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// attention (fused, flash-style): O = softmax(Q K^T * scale) V per head, without ever storing
// the N x M score matrix: an online softmax over key tiles keeps a running max and sum.
// Layouts: Q [N, C] row-major; KV [M, 2C] (K in columns [0, C), V in [C, 2C)); O [N, C];
// head h uses channels [h*D, (h+1)*D), D = C / heads = specialization constant 0 (HEAD_DIM,
// a multiple of 4). Q and KV are read as RGBA32F texel buffers (vectorised sampler path on
// lavapipe; cached reads on GPUs); no shared memory, so no assumption on its size.
// Work split: one invocation per (block of QUERIES query rows, head); invocations run along the
// queries of one head, so all lanes fetch the same K/V texels (a broadcast), and each fetch
// serves QUERIES rows. q and the D accumulators live in vec4 registers; scores of a tile of
// KEY_TILE keys are computed first, then the running max/sum are rescaled once per tile.
#include "common.glsl"
#include "params/attention.h"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint HEAD_DIM = 64;
layout(constant_id = 1) const uint QUERIES = 4;  // query rows per invocation (share each K/V fetch)
OFFNET_VEC4_INPUT(0, Q4)   // [N, C/4] texels
OFFNET_VEC4_INPUT(1, KV4)  // [M, 2C/4] texels
layout(std430, binding = 2) writeonly buffer OBuf { vec4 O4[]; };
layout(push_constant) uniform Push { AttentionParams p; };

const uint D4 = HEAD_DIM / 4u;
const uint KEY_TILE = 16u;

void main() {
    const uint c4 = p.channels / 4u;
    const uint query_blocks = (p.num_queries + QUERIES - 1u) / QUERIES;
    OFFNET_FOR_EACH_INDEX(item, query_blocks * p.heads) {
        const uint head = item / query_blocks;
        const uint n0 = (item % query_blocks) * QUERIES;
        const uint h4 = head * D4;
        vec4 q[QUERIES * D4];
        vec4 acc[QUERIES * D4];
        float running_max[QUERIES];
        float running_sum[QUERIES];
        for (uint i = 0u; i < QUERIES; ++i) {
            const uint n = min(n0 + i, p.num_queries - 1u);  // past the end: a valid row, not written
            for (uint j = 0u; j < D4; ++j) {
                q[i * D4 + j] = OFFNET_FETCH(Q4, n * c4 + h4 + j) * p.scale;
                acc[i * D4 + j] = vec4(0.0);
            }
            running_max[i] = -3.0e38;  // finite: no reliance on inf arithmetic in the driver
            running_sum[i] = 0.0;
        }
        for (uint m0 = 0u; m0 < p.num_keys; m0 += KEY_TILE) {
            const uint tile_len = min(KEY_TILE, p.num_keys - m0);
            float s[QUERIES * KEY_TILE];
            float tile_max[QUERIES];
            for (uint i = 0u; i < QUERIES; ++i) tile_max[i] = -3.0e38;
            for (uint t = 0u; t < KEY_TILE; ++t) {
                if (t >= tile_len) break;
                const uint krow = (m0 + t) * 2u * c4 + h4;
                vec4 d[QUERIES];
                for (uint i = 0u; i < QUERIES; ++i) d[i] = vec4(0.0);
                for (uint j = 0u; j < D4; ++j) {
                    const vec4 k = OFFNET_FETCH(KV4, krow + j);
                    for (uint i = 0u; i < QUERIES; ++i) d[i] += q[i * D4 + j] * k;
                }
                for (uint i = 0u; i < QUERIES; ++i) {
                    s[i * KEY_TILE + t] = d[i].x + d[i].y + d[i].z + d[i].w;
                    tile_max[i] = max(tile_max[i], s[i * KEY_TILE + t]);
                }
            }
            for (uint i = 0u; i < QUERIES; ++i) {
                const float new_max = max(running_max[i], tile_max[i]);
                const float correction = exp(running_max[i] - new_max);
                running_sum[i] *= correction;
                for (uint j = 0u; j < D4; ++j) acc[i * D4 + j] *= correction;
                running_max[i] = new_max;
            }
            for (uint t = 0u; t < KEY_TILE; ++t) {
                if (t >= tile_len) break;
                float w[QUERIES];
                for (uint i = 0u; i < QUERIES; ++i) {
                    w[i] = exp(s[i * KEY_TILE + t] - running_max[i]);
                    running_sum[i] += w[i];
                }
                const uint vrow = (m0 + t) * 2u * c4 + c4 + h4;
                for (uint j = 0u; j < D4; ++j) {
                    const vec4 v = OFFNET_FETCH(KV4, vrow + j);
                    for (uint i = 0u; i < QUERIES; ++i) acc[i * D4 + j] += w[i] * v;
                }
            }
        }
        for (uint i = 0u; i < QUERIES; ++i) {
            const uint n = n0 + i;
            if (n >= p.num_queries) break;
            const float inv = 1.0 / running_sum[i];
            for (uint j = 0u; j < D4; ++j) O4[n * c4 + h4 + j] = acc[i * D4 + j] * inv;
        }
    }
}
