// CPU reference forward pass of OFF-Net, written literally from spec section 2 with the
// reference ops of reference/ops (concatenation, 1x1 fusion conv and BatchNorm as specified, no
// folding), so that it checks the GPU path's algebraic shortcuts too.
#include <cmath>

#include "offnet/error.hpp"
#include "offnet/network.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet {
namespace {

constexpr float kEpsPatchAndSr = 1e-5f;  // patch_embedI.norm, attn.norm
constexpr float kEpsBlock = 1e-6f;       // blockI.J.norm1/norm2, normI

struct TokenMap {
    Tensor tokens;  // [h*w, C]
    int h = 0, w = 0;
};

}  // namespace

CpuNetwork::CpuNetwork(const StateDict& state)
    : state_(state), config_(derive_net_config(state)), info_(offnet_model_info(config_, &state)) {
    validate_state_dict(state_, config_);
}

const Tensor& CpuNetwork::w(const std::string& name) const {
    auto it = state_.tensors.find(name);
    require(it != state_.tensors.end(), "checkpoint has no entry '" + name + "'");
    return it->second;
}

Tensor CpuNetwork::forward(const Tensor& rgb, const Tensor& sn, NetFeatures* features) const {
    check_network_inputs(rgb, sn, config_.second_channels());
    const int H = static_cast<int>(rgb.shape[2]), W = static_cast<int>(rgb.shape[3]);

    // `p`: the stage's patch embedding, or the depth stream's (patch_embed1_depth).
    auto patch_embed = [&](int stage, const Tensor& map_chw, const std::string& p) {
        const int k = stage == 1 ? 7 : 3, s = stage == 1 ? 4 : 2;
        Tensor y = ref::conv2d(map_chw, w(p + ".proj.weight"), &w(p + ".proj.bias"), {s, s, k / 2, k / 2, 1});
        TokenMap out{ref::chw_to_tokens(y), static_cast<int>(y.shape[2]), static_cast<int>(y.shape[3])};
        out.tokens = ref::layernorm(out.tokens, w(p + ".norm.weight"), w(p + ".norm.bias"), kEpsPatchAndSr);
        return out;
    };

    auto block = [&](int stage, int j, TokenMap x) {
        const int i = stage - 1;
        const std::string p = "block" + std::to_string(stage) + "." + std::to_string(j) + ".";
        const int sr = config_.sr_ratios[i];
        // Attention.
        Tensor t = ref::layernorm(x.tokens, w(p + "norm1.weight"), w(p + "norm1.bias"), kEpsBlock);
        Tensor q = ref::linear(t, w(p + "attn.q.weight"), &w(p + "attn.q.bias"));
        Tensor src = t;
        if (sr > 1) {
            Tensor r = ref::conv2d(ref::tokens_to_chw(t, x.h, x.w), w(p + "attn.sr.weight"), &w(p + "attn.sr.bias"),
                                   {sr, sr, 0, 0, 1});
            src = ref::layernorm(ref::chw_to_tokens(r), w(p + "attn.norm.weight"), w(p + "attn.norm.bias"),
                                 kEpsPatchAndSr);
        }
        Tensor kv = ref::linear(src, w(p + "attn.kv.weight"), &w(p + "attn.kv.bias"));
        const auto [k, v] = ref::split_kv(kv);
        Tensor a = ref::attention(q, k, v, config_.heads[i]);
        x.tokens = ref::linear(a, w(p + "attn.proj.weight"), &w(p + "attn.proj.bias"), &x.tokens);
        // MixFFN.
        t = ref::layernorm(x.tokens, w(p + "norm2.weight"), w(p + "norm2.bias"), kEpsBlock);
        Tensor hdn = ref::linear(t, w(p + "mlp.fc1.weight"), &w(p + "mlp.fc1.bias"));
        const int hidden = static_cast<int>(hdn.shape[1]);
        Tensor dw = ref::conv2d(ref::tokens_to_chw(hdn, x.h, x.w), w(p + "mlp.dwconv.dwconv.weight"),
                                &w(p + "mlp.dwconv.dwconv.bias"), {1, 1, 1, 1, hidden});
        Tensor g = ref::gelu(ref::chw_to_tokens(dw));
        x.tokens = ref::linear(g, w(p + "mlp.fc2.weight"), &w(p + "mlp.fc2.bias"), &x.tokens);
        return x;
    };

    auto stage = [&](int s, const Tensor& input_chw, const std::string& embedding = "") {
        TokenMap x = patch_embed(s, input_chw, embedding.empty() ? "patch_embed" + std::to_string(s) : embedding);
        for (int j = 0; j < config_.depths[s - 1]; ++j) x = block(s, j, std::move(x));
        const std::string n = "norm" + std::to_string(s);
        x.tokens = ref::layernorm(x.tokens, w(n + ".weight"), w(n + ".bias"), kEpsBlock);
        return x;
    };

    // Stage 1 twice (shared weights; the depth stream has its own patch embedding), then the
    // cross-attention fusion (an ablation variant without it keeps the streams as they are: x1 = x,
    // y1 = y).
    TokenMap x = stage(1, rgb), y = stage(1, sn, config_.depth_stream ? "patch_embed1_depth" : "");
    Tensor x1 = x.tokens, y1 = y.tokens;
    if (config_.cross_attention) {
        Tensor f = ref::linear(ref::add(x.tokens, y.tokens), w("cam.fc.weight"), &w("cam.fc.bias"));
        Tensor a = ref::sigmoid(f);
        Tensor ones(a.shape, 1.0f);
        Tensor one_minus_a = ref::add(ones, ref::mul(a, Tensor(a.shape, -1.0f)));
        x1 = ref::add(ref::mul(a, x.tokens), x.tokens);
        y1 = ref::add(ref::mul(one_minus_a, y.tokens), y.tokens);
    }
    const int h4 = x.h, w4 = x.w, stages = config_.stages;
    std::vector<Tensor> c(static_cast<size_t>(stages));
    c[0] = ref::tokens_to_chw(x1, h4, w4);
    for (int s = 2; s <= stages; ++s) {
        const TokenMap out = stage(s, s == 2 ? ref::tokens_to_chw(ref::add(x1, y1), h4, w4) : c[size_t(s - 2)]);
        c[size_t(s - 1)] = ref::tokens_to_chw(out.tokens, out.h, out.w);
    }
    if (features) {
        (*features)["stage1_rgb"] = ref::tokens_to_chw(x.tokens, h4, w4);
        (*features)["stage1_sn"] = ref::tokens_to_chw(y.tokens, h4, w4);
        for (int i = 0; i < stages; ++i) (*features)["c" + std::to_string(i + 1)] = c[size_t(i)];
    }

    // Decoder: per-pixel linears, upsample to H/4, concat [c_stages, .., c1], fuse, BN, ReLU, pred.
    const int64_t d = config_.decoder_dim, n4 = int64_t(h4) * w4, width = stages * d;
    Tensor concat({n4, width});
    for (int i = 0; i < stages; ++i) {
        const std::string p = "head.linear_c" + std::to_string(i + 1) + ".proj.";
        const int hi = static_cast<int>(c[size_t(i)].shape[2]), wi = static_cast<int>(c[size_t(i)].shape[3]);
        Tensor lin = ref::linear(ref::chw_to_tokens(c[size_t(i)]), w(p + "weight"), &w(p + "bias"));
        Tensor up = ref::chw_to_tokens(ref::resize_bilinear(ref::tokens_to_chw(lin, hi, wi), h4, w4));
        const int64_t slot = stages - 1 - i;  // the deepest stage first
        for (int64_t r = 0; r < n4; ++r)
            for (int64_t ch = 0; ch < d; ++ch) concat.data[r * width + slot * d + ch] = up.data[r * d + ch];
    }
    Tensor fuse_w = w("head.linear_fuse.conv.weight").reshaped({d, width});
    Tensor fused = ref::linear(concat, fuse_w, nullptr);
    const Tensor &g = w("head.linear_fuse.bn.weight"), &b = w("head.linear_fuse.bn.bias");
    const Tensor &mean = w("head.linear_fuse.bn.running_mean"), &var = w("head.linear_fuse.bn.running_var");
    for (int64_t r = 0; r < n4; ++r)
        for (int64_t ch = 0; ch < d; ++ch) {
            float& v = fused.data[r * d + ch];
            v = (v - mean.data[ch]) / std::sqrt(var.data[ch] + 1e-5f) * g.data[ch] + b.data[ch];
            v = v > 0.0f ? v : 0.0f;
        }
    if (features) (*features)["head_fused"] = ref::tokens_to_chw(fused, h4, w4);
    Tensor pred_w = w("head.linear_pred.weight").reshaped({config_.num_classes, d});
    Tensor logits_tokens = ref::linear(fused, pred_w, &w("head.linear_pred.bias"));
    (void)H;
    (void)W;
    return ref::tokens_to_chw(logits_tokens, h4, w4);
}

}  // namespace offnet
