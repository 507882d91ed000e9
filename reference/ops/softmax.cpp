#include <algorithm>
#include <cmath>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor softmax(const Tensor& x) {
    require(x.rank() >= 1 && x.shape.back() > 0, "ref::softmax: needs a non-empty last dimension");
    const int64_t c = x.shape.back();
    Tensor y(x.shape);
    for (int64_t r = 0; r < x.numel() / c; ++r) {
        const float* in = x.ptr() + r * c;
        float* out = y.ptr() + r * c;
        float m = *std::max_element(in, in + c);
        double sum = 0.0;
        for (int64_t i = 0; i < c; ++i) sum += std::exp(double(in[i]) - m);
        for (int64_t i = 0; i < c; ++i) out[i] = static_cast<float>(std::exp(double(in[i]) - m) / sum);
    }
    return y;
}

}  // namespace offnet::ref
