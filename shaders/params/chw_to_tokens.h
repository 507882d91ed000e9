#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// [C, H, W] map -> tokens [H*W, C_out], channels C..C_out-1 zero (padding to a multiple of 4).
struct ChwToTokensParams {
    uint channels;
    uint channels_out;
    uint pixels;  // H * W
    uint pad0;
};
OFFNET_PARAMS_END
