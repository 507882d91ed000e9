#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Depthwise KxK convolution, stride 1, zero padding `pad`, on token maps, 4 channels at a time.
struct DwConvVec4Params {
    uint channels;  // multiple of 4
    uint height;
    uint width;
    uint kernel;    // square kernel size
    uint pad;
    uint flags;     // DWCONV_GELU
    uint pad0;
    uint pad1;
};
OFFNET_PARAMS_END
#define DWCONV_GELU 1u
