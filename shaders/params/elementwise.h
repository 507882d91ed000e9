#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Y[i] = op(A[i], B[i]) for i < n. The op is a specialization constant (ELEMENTWISE_* below).
struct ElementwiseParams {
    uint n;
    uint pad0;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
#define ELEMENTWISE_ADD 0u
#define ELEMENTWISE_MUL 1u
#define ELEMENTWISE_SIGMOID 2u
#define ELEMENTWISE_GELU 3u
#define ELEMENTWISE_RELU 4u
