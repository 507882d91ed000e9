// CPU reference forward pass of FuseNet (spec section 4), literal: conv, BatchNorm, ReLU per
// layer, the mean fusion (y + x) / 2 after each RGB block, max-pool with indices, max-unpool (to
// the pre-pool size), the classifier conv without BatchNorm or ReLU. Dropout is the identity
// (eval). Convs run as im2col + Eigen GEMM (ref::conv2d_im2col).
#include "model/fusenet/fusenet_arch.hpp"
#include "model/fusenet/fusenet_models.hpp"
#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::fusenet {
namespace {

class FuseNetCpu : public Model {
public:
    explicit FuseNetCpu(const StateDict& state) : state_(state), info_(model_info(state)) {
        validate_state_dict(state_);
    }
    const ModelInfo& info() const override { return info_; }
    Tensor forward(const Tensor& rgb, const Tensor& depth, ModelFeatures* features) const override;

private:
    const Tensor& w(const std::string& n) const {
        auto it = state_.tensors.find(n);
        require(it != state_.tensors.end(), "checkpoint has no entry '" + n + "'");
        return it->second;
    }
    // A CBR block; the decoder's last block ends in the plain classifier conv.
    Tensor block(Tensor x, const Block& b, bool classifier_last = false) const {
        for (size_t i = 0; i < b.outs.size(); ++i) {
            x = ref::conv2d_im2col(x, w(b.conv(i) + ".weight"), &w(b.conv(i) + ".bias"), {1, 1, 1, 1, 1});
            if (classifier_last && i + 1 == b.outs.size()) break;
            const std::string n = b.bn(i);
            x = ref::relu(ref::batchnorm(x, w(n + ".weight"), w(n + ".bias"), w(n + ".running_mean"),
                                         w(n + ".running_var"), kBatchNormEps));
        }
        return x;
    }

    StateDict state_;
    ModelInfo info_;
};

Tensor FuseNetCpu::forward(const Tensor& rgb, const Tensor& depth, ModelFeatures* features) const {
    info_.check_inputs(rgb, depth);
    auto keep = [&](const std::string& name, const Tensor& t) {
        if (features) (*features)[name] = t;
    };
    Tensor d = depth, y = rgb;
    std::vector<Tensor> offsets(6);
    int pre_h[6] = {}, pre_w[6] = {};
    for (int k = 1; k <= 5; ++k) {
        d = block(d, encoder_block("DEPTH", k));
        keep("d" + std::to_string(k), d);
        y = block(y, encoder_block("RGB", k));
        y = ref::mul(ref::add(y, d), Tensor(y.shape, 0.5f));  // (y + x_k) / 2
        keep("f" + std::to_string(k), y);
        pre_h[k] = static_cast<int>(y.dim(2));
        pre_w[k] = static_cast<int>(y.dim(3));
        auto [pooled, off] = ref::maxpool2x2_with_offsets(y);
        y = std::move(pooled);
        offsets[k] = std::move(off);
        keep("p" + std::to_string(k), y);
        keep("id" + std::to_string(k), offsets[k]);
        if (k < 5) d = ref::maxpool2x2_with_offsets(d).first;  // the depth stream's indices are unused
    }
    for (int k = 5; k >= 1; --k) {
        y = ref::maxunpool2x2(y, offsets[k], pre_h[k], pre_w[k]);
        y = block(y, decoder_block(k, info_.num_classes), k == 1);
        if (k > 1) keep("dec" + std::to_string(k), y);
    }
    return y;
}

}  // namespace

std::unique_ptr<Model> make_cpu_model(const StateDict& state) { return std::make_unique<FuseNetCpu>(state); }

}  // namespace offnet::fusenet
