#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Y[r, :] = (X[r, :] - mean) / sqrt(var + eps) * gamma + beta, over `cols` channels per row.
struct LayerNormParams {
    uint rows;
    uint cols;
    float eps;
    uint pad0;
};
OFFNET_PARAMS_END
