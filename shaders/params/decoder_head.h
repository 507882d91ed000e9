#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// The folded decoder's tail, per output pixel p of the h x w grid (tokens, C channels):
//   z = relu(Z1[p] + up(L2)[p] + up(L3)[p] + up(L4)[p]);  logits[p] = z P + bias  (4 columns)
// up = bilinear resize to h x w with align_corners = False; L_i is [h_i * w_i, C].
struct DecoderHeadParams {
    uint height;
    uint width;
    uint channels;  // C, a multiple of 4
    uint pad0;
    uint low_h[4];  // sizes of L2, L3, L4 in entries 0..2 (entry 3 unused)
    uint low_w[4];
};
OFFNET_PARAMS_END
