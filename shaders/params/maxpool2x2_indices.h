#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// 2x2 stride-2 max-pool (floor mode) that also records each maximum's window offset.
struct MaxPool2x2IndicesParams {
    uint channels4;  // channels / 4
    uint in_h;
    uint in_w;
    uint out_h;      // in_h / 2 (floor)
    uint out_w;
    uint pad0;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
