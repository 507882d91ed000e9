#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// uint8 HWC image -> cv::resize INTER_LINEAR (OpenCV's 8-bit fixed-point path) -> / 255 ->
// 1x3xHxW float32 RGB (spec section 1; reference/ops/prepare_inputs.cpp prepare_rgb).
// The coefficient table is computed on the host exactly as OpenCV does (float64/float32 mix,
// 11-bit weights); see host/ops/prepare_rgb.cpp.
struct PrepareRgbParams {
    uint in_w;
    uint in_h;
    uint out_w;
    uint out_h;
    uint flags;  // PREPARE_RGB_* bits below
    uint pad0;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
#define PREPARE_RGB_BGR 1u  // source bytes are B, G, R (OpenCV's imread order); output is RGB
