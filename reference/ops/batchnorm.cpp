#include <cmath>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor batchnorm(const Tensor& x, const Tensor& gamma, const Tensor& beta, const Tensor& mean, const Tensor& var,
                 float eps) {
    require(x.rank() >= 3, "ref::batchnorm: input must be [1,C,H,W], got " + x.shape_str());
    const int64_t c = x.dim(-3), hw = x.dim(-2) * x.dim(-1);
    for (const Tensor* t : {&gamma, &beta, &mean, &var})
        require(t->numel() == c, "ref::batchnorm: parameters must have C = " + std::to_string(c) + " values");
    Tensor y = x;
    for (int64_t ch = 0; ch < c; ++ch) {
        const float inv_std = 1.0f / std::sqrt(var.data[ch] + eps);
        float* p = y.ptr() + ch * hw;
        for (int64_t i = 0; i < hw; ++i) p[i] = (p[i] - mean.data[ch]) * inv_std * gamma.data[ch] + beta.data[ch];
    }
    return y;
}

}  // namespace offnet::ref
