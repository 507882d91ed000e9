#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Max-pool (PyTorch max_pool2d, floor mode, -inf padding) on token maps; sizes in pixels,
// strides and offsets in texels (4 channels).
struct MaxPool2dParams {
    uint channels4;  // output channels / 4
    uint in_h;
    uint in_w;
    uint out_h;
    uint out_w;
    uint kernel;
    uint stride;
    uint pad;
    uint in_stride4;  // texels from one input pixel to the next
    uint in_offset4;  // texel of channel 0 in each input pixel
    uint pad0;
    uint pad1;
};
OFFNET_PARAMS_END
