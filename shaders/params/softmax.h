#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Y[r, :] = softmax(X[r, :]) over `cols` values per row.
struct SoftmaxParams {
    uint rows;
    uint cols;
    uint pad0;
    uint pad1;
};
OFFNET_PARAMS_END
