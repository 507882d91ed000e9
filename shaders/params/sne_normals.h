#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// SNE surface normals (spec section 3; reference/ops/sne_normals.cpp).
struct SneNormalsParams {
    uint width;
    uint height;
    float fx;
    float fy;
    float cx;
    float cy;     // K12 as read; SNE_SHIFT_CY subtracts 8 in float32 in the shader
    uint flags;   // SNE_* bits below
    uint pad0;
};
OFFNET_PARAMS_END
#define SNE_SHIFT_CY 1u  // the published ORFD loader's cy = K12 - 8
#define SNE_TWO_TAP 2u   // SneGradient::TwoTap (default, unset: the published conv2d gradients)
#define SNE_MASK_Y 4u    // SneOptions::mask_nonpositive_y: Z = Y = 0 where Y <= 0 (SNE-RoadSeg original)
