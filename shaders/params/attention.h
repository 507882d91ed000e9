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
    uint flags;  // ATTENTION_* bits below (attention_d64 only; 0 for the generic shader)
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
// KV rows hold 2C + 4 columns: after K and V, column 2C is a per-key score bias b[m] added to
// q . k[m] (before the softmax) and columns 2C+1..2C+3 are padding.
#define ATTENTION_KEY_BIAS 1u
// O = softmax(...) V + bias[c] + residual[n, c] (the folded output projection's bias and the
// block's residual).
#define ATTENTION_BIAS_RESIDUAL 2u
