#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Bilinear resize with align_corners = False (half-pixel centres, PyTorch F.interpolate).
struct ResizeBilinearParams {
    uint channels;
    uint in_h;
    uint in_w;
    uint out_h;
    uint out_w;
    uint flags;  // RESIZE_* bits below
    uint pad0;
    uint pad1;
};
OFFNET_PARAMS_END
#define RESIZE_HWC 1u         // tensors are [H*W, C] tokens instead of [C, H, W]
#define RESIZE_ACCUMULATE 2u  // Y += resize(X) instead of Y = resize(X)
#define RESIZE_RELU 4u        // then max(Y, 0) (the decoder's ReLU fused into its last resize)
