#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Direct 2-D convolution, batch 1, PyTorch weight layout [Cout, Cin/groups, KH, KW].
struct Conv2dParams {
    uint cin;
    uint in_h;
    uint in_w;
    uint cout;
    uint out_h;
    uint out_w;
    uint kernel_h;
    uint kernel_w;
    uint stride_y;
    uint stride_x;
    uint pad_y;
    uint pad_x;
    uint groups;
    uint flags;  // CONV2D_* bits below
    uint pad0;
    uint pad1;
};
OFFNET_PARAMS_END
#define CONV2D_HAS_BIAS 1u
#define CONV2D_INPUT_HWC 2u   // input is tokens [H*W, Cin] instead of [Cin, H, W]
#define CONV2D_OUTPUT_HWC 4u  // output is tokens [OH*OW, Cout] instead of [Cout, OH, OW]
#define CONV2D_GELU 8u        // exact (erf) GELU on the output
