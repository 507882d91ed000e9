#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// A [C, H, W] image -> the tokens of its block x block space-to-depth map, shifted by `pad`:
// Y[by * blocks_w + bx, (dy * block + dx) * C + c] = X[c, by*block - pad + dy, bx*block - pad + dx]
// (0 outside the image); tokens are token_width = block*block*C rounded up to 4 wide, zero-padded.
struct SpaceToDepthParams {
    uint channels;  // C
    uint height;
    uint width;
    uint block;
    uint pad;
    uint blocks_h;
    uint blocks_w;
    uint token_width;
};
OFFNET_PARAMS_END
