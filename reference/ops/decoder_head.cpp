// CPU reference of shaders/decoder_head.comp, composed from the reference ops it fuses.
#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor decoder_head(const Tensor& z1, int h, int w, const Tensor* const low[3], const int low_h[3], const int low_w[3],
                    const Tensor& pred, const Tensor& pred_bias) {
    require(z1.rank() == 2 && z1.shape[0] == int64_t(h) * w, "ref::decoder_head: z1 must be [h*w, C]");
    Tensor z = z1;
    for (int i = 0; i < 3; ++i)
        z = add(z, chw_to_tokens(resize_bilinear(tokens_to_chw(*low[i], low_h[i], low_w[i]), h, w)));
    z = relu(z);
    // pred is [C, 4] (K x N); linear() takes nn.Linear's [N, K].
    return linear(z, transpose2d(pred), &pred_bias);
}

}  // namespace offnet::ref
