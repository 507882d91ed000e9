#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// O[n, h*d + j] = sum_m softmax_m(Q[n, h*d:] . K[m, h*d:] * scale) V[m, h*d + j]
// Q: [N, C]; KV: [M, 2C] with K in columns [0, C) and V in [C, 2C); O: [N, C]; C = heads * d.
struct AttentionParams {
    uint num_queries;
    uint num_keys;
    uint channels;
    uint heads;
    float scale;
    uint pad0;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
