#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Cross-attention fusion: a = sigmoid(F), X1 = a*X + X, Y1 = (1-a)*Y + Y; writes X1 and X1 + Y1.
struct CamFusionParams {
    uint n;
    uint pad0;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
