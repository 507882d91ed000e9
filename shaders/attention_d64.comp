#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// attention_d64: the fused flash-style attention of attention.comp for head dim 64 (every MiT
// stage of OFF-Net), with every register a named variable instead of an indexed array, so that
// blocks of 8 query rows do not fall into per-lane scratch memory on lavapipe.
// O = softmax(Q K^T * scale) V per head, never storing the N x M score matrix: online softmax
// over tiles of 8 keys (running max and sum rescaled once per tile).
// Layouts: Q [N, C]; KV [M, 2C] (K in columns [0, C), V in [C, 2C)); O [N, C]; head h uses
// channels [64h, 64h + 64). Q and KV are read as RGBA32F texel buffers; no shared memory.
// Work split: one invocation per (block of QUERIES query rows, head), QUERIES a -D define (1, 4, 8
// or 16; 1 is the compact form for drivers other than lavapipe: SwiftShader's compiler took over
// 5.6 GB and failed on 4 rows, 5 s on 2, 0.3 s on 1);
// invocations run along the queries of one head, so all lanes fetch the same K/V texels and each
// fetch serves QUERIES rows. Keys past the end of the last tile are clamped and masked (weight 0).
// Flags (params/attention.h): ATTENTION_KEY_BIAS adds a per-key score bias stored after V;
// ATTENTION_BIAS_RESIDUAL adds bias + residual to the output. With both, and Q/K/V folded on the
// host, one dispatch is a whole single-head attention block (q and proj linears included).
#ifndef QUERIES
#define QUERIES 8
#endif
#include "common.glsl"
#include "params/attention.h"

layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, Q4)   // [N, C/4] texels
OFFNET_VEC4_INPUT(1, KV4)  // [M, 2C/4] texels ([M, (2C+4)/4] with a key bias)
OFFNET_VEC4_INPUT(2, Bias4)  // [C/4] texels (ATTENTION_BIAS_RESIDUAL)
OFFNET_VEC4_INPUT(3, Res4)   // [N, C/4] texels (ATTENTION_BIAS_RESIDUAL)
layout(std430, binding = 4) writeonly buffer OBuf { OFFNET_STORED_VEC4 O4[]; };  // fp32 or fp16 (common.glsl)
layout(push_constant) uniform Push { AttentionParams p; };
// p.flags as a specialization constant: the flagged fetches are compiled in or out, never a
// branch around a texel fetch (that made the folded form 25% slower on lavapipe).
layout(constant_id = 0) const uint FLAGS = 0u;

#if QUERIES == 1
#define FOR_Q(M, A) M(0, A)
#define FOR_Q2(M, A, B) M(0, A, B)
#elif QUERIES == 4
#define FOR_Q(M, A) M(0, A) M(1, A) M(2, A) M(3, A)
#define FOR_Q2(M, A, B) M(0, A, B) M(1, A, B) M(2, A, B) M(3, A, B)
#elif QUERIES == 8
#define FOR_Q(M, A) M(0, A) M(1, A) M(2, A) M(3, A) M(4, A) M(5, A) M(6, A) M(7, A)
#define FOR_Q2(M, A, B) M(0, A, B) M(1, A, B) M(2, A, B) M(3, A, B) M(4, A, B) M(5, A, B) M(6, A, B) M(7, A, B)
#elif QUERIES == 16
#define FOR_Q(M, A) M(0, A) M(1, A) M(2, A) M(3, A) M(4, A) M(5, A) M(6, A) M(7, A) M(8, A) M(9, A) M(10, A) M(11, A) M(12, A) M(13, A) M(14, A) M(15, A)
#define FOR_Q2(M, A, B) M(0, A, B) M(1, A, B) M(2, A, B) M(3, A, B) M(4, A, B) M(5, A, B) M(6, A, B) M(7, A, B) M(8, A, B) M(9, A, B) M(10, A, B) M(11, A, B) M(12, A, B) M(13, A, B) M(14, A, B) M(15, A, B)
#else
#error "QUERIES must be 1, 4, 8 or 16"
#endif
// The 16 texels of a 64-wide head, and the 8 keys of a tile.
#define FOR_D(M, Q, A) M(Q, 0, A) M(Q, 1, A) M(Q, 2, A) M(Q, 3, A) M(Q, 4, A) M(Q, 5, A) M(Q, 6, A) \
    M(Q, 7, A) M(Q, 8, A) M(Q, 9, A) M(Q, 10, A) M(Q, 11, A) M(Q, 12, A) M(Q, 13, A) M(Q, 14, A) M(Q, 15, A)
#define FOR_T(M) M(0) M(1) M(2) M(3) M(4) M(5) M(6) M(7)
#define FOR_T2(M, A) M(0, A) M(1, A) M(2, A) M(3, A) M(4, A) M(5, A) M(6, A) M(7, A)
const uint KEY_TILE = 8u;

#define DECLARE_QJ(Q, J, _) const vec4 q_##Q##_##J = OFFNET_FETCH(Q4, n_##Q * c4 + h4 + J) * p.scale; \
    vec4 o_##Q##_##J = vec4(0.0);
#define DECLARE_QUERY(Q, _)                                                          \
    const uint n_##Q = min(n0 + Q, p.num_queries - 1u); /* past the end: not written */ \
    FOR_D(DECLARE_QJ, Q, _)                                                            \
    float running_max_##Q = -3.0e38; /* finite: no inf arithmetic in the driver */     \
    float running_sum_##Q = 0.0;
#define DECLARE_TILE_MAX(Q, _) float tile_max_##Q = -3.0e38;
// Scores of the tile's 8 keys, texel by texel of the head: for texel J, the 8 keys' K texels,
// then every query's 8 scalar dot products take their four products in a row (scalar
// accumulators: 8 x 8 floats a lane, where vec4 partial sums were 8 x 8 vec4s on the stack).
// 1.05-1.09x against key by key with vec4 partial sums (the order 10f5ef3 kept; the same
// texel order with vec4 sums had been slower).
#define FOR_T3(M, A, B) M(0, A, B) M(1, A, B) M(2, A, B) M(3, A, B) M(4, A, B) M(5, A, B) M(6, A, B) M(7, A, B)
#define KEY_ROW(T)                                                                   \
    const uint key_##T = m0 + T;                                                     \
    const bool valid_##T = key_##T < p.num_keys;                                     \
    const uint krow_##T = min(key_##T, p.num_keys - 1u) * kv_stride + h4;            \
    const float kb_##T = key_bias ? OFFNET_FETCH(KV4, krow_##T - h4 + 2u * c4).x : 0.0;
#define DECLARE_SACC(T, Q) float sacc_##Q##_##T = 0.0;
#define DECLARE_SACC_Q(Q, _) FOR_T2(DECLARE_SACC, Q)
#define FETCH_KT(T, J) const vec4 k_##T##_##J = OFFNET_FETCH(KV4, krow_##T + J);
#define QK_STEP(T, Q, J)                                                             \
    sacc_##Q##_##T = fma(q_##Q##_##J.x, k_##T##_##J.x, sacc_##Q##_##T);              \
    sacc_##Q##_##T = fma(q_##Q##_##J.y, k_##T##_##J.y, sacc_##Q##_##T);              \
    sacc_##Q##_##T = fma(q_##Q##_##J.z, k_##T##_##J.z, sacc_##Q##_##T);              \
    sacc_##Q##_##T = fma(q_##Q##_##J.w, k_##T##_##J.w, sacc_##Q##_##T);
#define QK_QUERY(Q, J, _) FOR_T3(QK_STEP, Q, J)
#define QK_TEXEL(_, J, __) { FOR_T2(FETCH_KT, J) FOR_Q2(QK_QUERY, J, _) }
#define SCORE2(Q, T)                                                                 \
    const float s_##Q##_##T = valid_##T ? sacc_##Q##_##T + kb_##T : -3.0e38;         \
    tile_max_##Q = max(tile_max_##Q, s_##Q##_##T);
#define SCORES_T(T) FOR_Q(SCORE2, T)
// The accumulators' rescale by the correction happens in P V (PV_TEXEL), where each o_Q_J is in
// a register anyway: a separate pass took one more load and store of every accumulator a tile.
#define RESCALE(Q, _)                                                                \
    const float new_max_##Q = max(running_max_##Q, tile_max_##Q);                    \
    const float correction_##Q = exp(running_max_##Q - new_max_##Q);                 \
    running_sum_##Q *= correction_##Q;                                               \
    running_max_##Q = new_max_##Q;
#define WEIGHT(Q, T)                                                                 \
    const float w_##Q##_##T = exp(s_##Q##_##T - running_max_##Q);                    \
    running_sum_##Q += w_##Q##_##T;
// P V, texel by texel of the head: for texel J, the tile's 8 V texels, then every query's
// accumulator o_Q_J takes all 8 keys while it is in a register (key by key, the 8 x 16
// accumulators went through the stack once per key: 1.15x faster on lavapipe, 244 -> 205-215 ms
// on stage 1's shape). The dot products and P V use fma(): 1.2-1.3x on lavapipe (see
// gemm_vec4.comp's FMA_ONE). Tried and not kept: 16 queries or 16 keys a tile (within noise).
#define FETCH_V(T, J) const vec4 v_##T##_##J = OFFNET_FETCH(KV4, krow_##T + c4 + J);
#define PV_STEP(Q, T, J) o_##Q##_##J = fma(vec4(w_##Q##_##T), v_##T##_##J, o_##Q##_##J);
#define PV_KEY(T, J) FOR_Q2(PV_STEP, T, J)
#define PV_RESCALE(Q, J) o_##Q##_##J *= correction_##Q;
#define PV_TEXEL(_, J, __) { FOR_T2(FETCH_V, J) FOR_Q(PV_RESCALE, J) FOR_T2(PV_KEY, J) }
#define KEY_WEIGHTS(T) FOR_Q(WEIGHT, T)
// An if on the specialization constant, not a select between two stored forms: with fp16
// storage SwiftShader's compiler took 4.4 GB and a minute on the select, 0.5 s on the if.
#define STORE_J(Q, J, _)                                                             \
    {                                                                                \
        vec4 out_##Q##_##J = o_##Q##_##J * inv_##Q;                                  \
        if (bias_residual)                                                           \
            out_##Q##_##J += OFFNET_FETCH(Bias4, h4 + J) + OFFNET_FETCH(Res4, n0_##Q * c4 + h4 + J); \
        O4[n0_##Q * c4 + h4 + J] = OFFNET_STORE_VEC4(out_##Q##_##J);                 \
    }
#define STORE_QUERY(Q, _)                                                            \
    if (n0 + Q < p.num_queries) {                                                    \
        const uint n0_##Q = n0 + Q;                                                  \
        const float inv_##Q = 1.0 / running_sum_##Q;                                 \
        FOR_D(STORE_J, Q, _)                                                         \
    }

void main() {
    const uint c4 = p.channels / 4u;
    const bool key_bias = (FLAGS & ATTENTION_KEY_BIAS) != 0u;
    const bool bias_residual = (FLAGS & ATTENTION_BIAS_RESIDUAL) != 0u;
    const uint kv_stride = 2u * c4 + (key_bias ? 1u : 0u);  // texels per KV row
    const uint query_blocks = (p.num_queries + QUERIES - 1u) / QUERIES;
    OFFNET_FOR_EACH_INDEX(item, query_blocks * p.heads) {
        const uint head = item / query_blocks;
        const uint n0 = (item % query_blocks) * QUERIES;
        const uint h4 = head * 16u;
        FOR_Q(DECLARE_QUERY, _)
        for (uint m0 = 0u; m0 < p.num_keys; m0 += KEY_TILE) {
            FOR_Q(DECLARE_TILE_MAX, _)
            FOR_T(KEY_ROW)
            FOR_Q(DECLARE_SACC_Q, _)
            FOR_D(QK_TEXEL, _, _)
            FOR_T(SCORES_T)
            FOR_Q(RESCALE, _)
            FOR_T(KEY_WEIGHTS)
            FOR_D(PV_TEXEL, _, _)
        }
        FOR_Q(STORE_QUERY, _)
    }
}
