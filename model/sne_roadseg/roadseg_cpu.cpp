// CPU reference forward pass of SNE-RoadSeg / RoadSeg (spec section 4), literal: every conv,
// then BatchNorm as BatchNorm, ReLU, the five fusion sums, concatenations as concatenations,
// upsampling (align_corners = True) as its own step. Nothing folded, so it checks the device
// path's folds and fusions. Convs run as im2col + Eigen GEMM (ref::conv2d_im2col).
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"
#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::roadseg {
namespace {

class RoadSegCpu : public Model {
public:
    explicit RoadSegCpu(const StateDict& state) : state_(state), info_(model_info(state)) {
        validate_state_dict(state_, info_.kind == ModelKind::RoadSegDepth);
    }
    const ModelInfo& info() const override { return info_; }
    Tensor forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features) const override;

private:
    const Tensor& w(const std::string& name) const {
        auto it = state_.tensors.find(name);
        require(it != state_.tensors.end(), "checkpoint has no entry '" + name + "'");
        return it->second;
    }
    Tensor conv(const Tensor& x, const std::string& p, int stride, int pad) const {
        const Tensor* bias = state_.tensors.count(p + ".bias") ? &w(p + ".bias") : nullptr;
        return ref::conv2d_im2col(x, w(p + ".weight"), bias, {stride, stride, pad, pad, 1});
    }
    Tensor bn(const Tensor& x, const std::string& p) const {
        return ref::batchnorm(x, w(p + ".weight"), w(p + ".bias"), w(p + ".running_mean"), w(p + ".running_var"),
                              kBatchNormEps);
    }
    Tensor bottleneck(const Tensor& x, const Bottleneck& b) const {
        Tensor y = ref::relu(bn(conv(x, b.prefix + "conv1", 1, 0), b.prefix + "bn1"));
        y = ref::relu(bn(conv(y, b.prefix + "conv2", b.stride, 1), b.prefix + "bn2"));
        y = bn(conv(y, b.prefix + "conv3", 1, 0), b.prefix + "bn3");
        const Tensor shortcut =
            b.downsample ? bn(conv(x, b.prefix + "downsample.0", b.stride, 0), b.prefix + "downsample.1") : x;
        return ref::relu(ref::add(y, shortcut));
    }
    Tensor stage(Tensor x, const std::string& encoder, int s) const {
        for (const Bottleneck& b : stage_blocks(encoder, s)) x = bottleneck(x, b);
        return x;
    }
    // upsample_layer: bilinear x2 (align_corners) -> 3x3 conv -> BN -> ReLU.
    Tensor upsample_layer(const Tensor& x, const std::string& p) const {
        const Tensor up = ref::resize_bilinear_align_corners(x, int(x.dim(-2)) * 2, int(x.dim(-1)) * 2);
        return ref::relu(bn(conv(up, p + ".conv1", 1, 1), p + ".bn1"));
    }
    // conv_block_nested: (3x3 conv -> BN -> ReLU) twice.
    Tensor conv_block(const Tensor& x, const std::string& p) const {
        const Tensor y = ref::relu(bn(conv(x, p + ".conv1", 1, 1), p + ".bn1"));
        return ref::relu(bn(conv(y, p + ".conv2", 1, 1), p + ".bn2"));
    }

    StateDict state_;
    ModelInfo info_;
};

Tensor RoadSegCpu::forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features) const {
    info_.check_inputs(rgb, second);
    auto keep = [&](const std::string& name, const Tensor& t) {
        if (features) (*features)[name] = t;
    };
    // x[L][j] = x_L_j; the encoder gives x_L_0 (fused sums), the decoder the rest.
    std::vector<std::vector<Tensor>> x(6);
    Tensor a = ref::relu(bn(conv(second, "encoder_another_conv1", 2, 3), "encoder_another_bn1"));
    Tensor r = ref::relu(bn(conv(rgb, "encoder_rgb_conv1", 2, 3), "encoder_rgb_bn1"));
    keep("another_stem", a);
    keep("rgb_stem", r);
    x[1].push_back(ref::add(r, a));
    r = ref::maxpool2d(x[1][0], 3, 2, 1);
    a = ref::maxpool2d(a, 3, 2, 1);
    for (int s = 1; s <= 4; ++s) {
        r = stage(r, "encoder_rgb_", s);
        a = stage(a, "encoder_another_", s);
        keep("rgb_layer" + std::to_string(s), r);
        keep("another_layer" + std::to_string(s), a);
        r = ref::add(r, a);  // only the RGB stream continues from the fused sum
        x[s + 1].push_back(r);
    }
    for (const DecoderNode& n : decoder_nodes()) {
        std::vector<const Tensor*> parts;
        for (const Tensor& t : x[n.level]) parts.push_back(&t);
        const Tensor up = upsample_layer(x[n.level + 1][n.index - 1], n.up());
        parts.push_back(&up);
        x[n.level].push_back(conv_block(ref::concat_channels(parts), n.conv()));
    }
    for (int level = 1; level <= 5; ++level)
        for (size_t j = 0; j < x[level].size(); ++j)
            keep("x" + std::to_string(level) + "_" + std::to_string(j), x[level][j]);
    return upsample_layer(x[1][4], "final");
}

}  // namespace

std::unique_ptr<Model> make_cpu_model(const StateDict& state) { return std::make_unique<RoadSegCpu>(state); }

}  // namespace offnet::roadseg
