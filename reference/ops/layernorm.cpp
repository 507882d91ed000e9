#include <cmath>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor layernorm(const Tensor& x, const Tensor& gamma, const Tensor& beta, float eps) {
    require(x.rank() >= 1, "ref::layernorm: empty input");
    const int64_t c = x.shape.back();
    require(gamma.numel() == c && beta.numel() == c, "ref::layernorm: gamma/beta must have C values");
    Tensor y(x.shape);
    const int64_t rows = x.numel() / c;
    for (int64_t r = 0; r < rows; ++r) {
        const float* in = x.ptr() + r * c;
        float* out = y.ptr() + r * c;
        double mean = 0.0;  // double accumulation: the reference must be the more accurate side
        for (int64_t i = 0; i < c; ++i) mean += in[i];
        mean /= double(c);
        double var = 0.0;
        for (int64_t i = 0; i < c; ++i) var += (in[i] - mean) * (in[i] - mean);
        var /= double(c);
        const double inv = 1.0 / std::sqrt(var + eps);
        for (int64_t i = 0; i < c; ++i)
            out[i] = static_cast<float>((in[i] - mean) * inv * gamma.data[i] + beta.data[i]);
    }
    return y;
}

}  // namespace offnet::ref
