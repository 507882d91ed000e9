#include "model/blocks/conv_batchnorm.hpp"

#include <cmath>

#include "offnet/error.hpp"

namespace offnet::blocks {

FoldedConv fold_conv_batchnorm(const StateDict& state, const std::string& conv, const std::string& bn, float eps) {
    auto get = [&](const std::string& n) -> const Tensor& {
        auto it = state.tensors.find(n);
        require(it != state.tensors.end(), "checkpoint has no entry '" + n + "'");
        return it->second;
    };
    const Tensor& w = get(conv + ".weight");
    const Tensor* b = state.tensors.count(conv + ".bias") ? &get(conv + ".bias") : nullptr;
    const Tensor &gamma = get(bn + ".weight"), &beta = get(bn + ".bias");
    const Tensor &mean = get(bn + ".running_mean"), &var = get(bn + ".running_var");
    const int64_t cout = w.shape.at(0), per_out = w.numel() / cout;
    FoldedConv f{Tensor(w.shape), Tensor({cout})};
    for (int64_t o = 0; o < cout; ++o) {
        const double scale = double(gamma.data[o]) / std::sqrt(double(var.data[o]) + double(eps));
        for (int64_t i = 0; i < per_out; ++i)
            f.weight.data[o * per_out + i] = static_cast<float>(w.data[o * per_out + i] * scale);
        f.bias.data[o] = static_cast<float>(((b ? b->data[o] : 0.0) - mean.data[o]) * scale + beta.data[o]);
    }
    return f;
}

Tensor pad_conv_channels(const Tensor& w, int64_t cout, int64_t cin) {
    require(w.rank() == 4 && w.shape[0] <= cout && w.shape[1] <= cin,
            "pad_conv_channels: cannot shrink " + w.shape_str());
    const int64_t taps = w.shape[2] * w.shape[3];
    Tensor p({cout, cin, w.shape[2], w.shape[3]});
    for (int64_t o = 0; o < w.shape[0]; ++o)
        for (int64_t c = 0; c < w.shape[1]; ++c)
            for (int64_t k = 0; k < taps; ++k)
                p.data[(o * cin + c) * taps + k] = w.data[(o * w.shape[1] + c) * taps + k];
    return p;
}

Tensor pad_vector(const Tensor& b, int64_t n) {
    require(b.numel() <= n, "pad_vector: cannot shrink");
    Tensor p({n});
    std::copy(b.data.begin(), b.data.end(), p.data.begin());
    return p;
}

}  // namespace offnet::blocks
