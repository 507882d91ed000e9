#include "offnet/net_config.hpp"
#include "offnet/network.hpp"

#include <algorithm>
#include <map>
#include <sstream>

#include "core/text.hpp"
#include "offnet/error.hpp"

namespace offnet {

namespace {

struct VariantDepths {
    const char* name;
    std::array<int, 4> depths;
};
// Spec section 2, table of encoder sizes.
constexpr VariantDepths kVariants[] = {
    {"b1", {2, 2, 2, 2}}, {"b2", {3, 4, 6, 3}}, {"b3", {3, 4, 18, 3}}, {"b4", {3, 8, 27, 3}}, {"b5", {3, 6, 40, 3}},
};

std::string depths_string(const std::array<int, 4>& d) {
    std::ostringstream s;
    s << "[" << d[0] << ", " << d[1] << ", " << d[2] << ", " << d[3] << "]";
    return s.str();
}

// Builds entry lists in state_dict order, with the shapes as int64.
class EntryListBuilder {
public:
    void add(const std::string& name, std::vector<int64_t> shape) { list.emplace_back(name, std::move(shape)); }
    void linear(const std::string& prefix, int64_t out, int64_t in) {
        add(prefix + ".weight", {out, in});
        add(prefix + ".bias", {out});
    }
    void conv(const std::string& prefix, int64_t out, int64_t in_per_group, int64_t k, bool bias = true) {
        add(prefix + ".weight", {out, in_per_group, k, k});
        if (bias) add(prefix + ".bias", {out});
    }
    void layer_norm(const std::string& prefix, int64_t c) {
        add(prefix + ".weight", {c});
        add(prefix + ".bias", {c});
    }
    EntryList list;
};

// `c` cut to its first `stages` encoder stages (an ablation variant): no blocks past them.
NetConfig with_stages(NetConfig c, int stages) {
    c.stages = stages;
    for (int i = stages; i < 4; ++i) c.depths[size_t(i)] = 0;
    return c;
}

}  // namespace

std::string NetConfig::id() const {
    return variant + (stages < 4 ? "-s" + std::to_string(stages) : "") + (cross_attention ? "" : "-sum") +
           (depth_stream ? "-depth" : "");
}

std::vector<std::string> ablation_variants() { return {"b2-s1", "b2-s2", "b2-s3", "b2-sum", "b2-depth"}; }

NetConfig net_config_for_variant(const std::string& variant) {
    const std::string v = starts_with(variant, "mit_") ? variant.substr(4) : variant;
    const size_t dash = v.find('-');
    const std::string encoder = v.substr(0, dash), ablation = dash == std::string::npos ? "" : v.substr(dash + 1);
    for (const auto& known : kVariants) {
        if (encoder != known.name) continue;
        NetConfig c;
        c.variant = known.name;
        c.depths = known.depths;
        if (ablation == "sum") {
            c.cross_attention = false;
        } else if (ablation == "depth") {
            c.depth_stream = true;
        } else if (ablation.size() == 2 && ablation[0] == 's' && ablation[1] >= '1' && ablation[1] <= '3') {
            c = with_stages(c, ablation[1] - '0');
        } else if (dash != std::string::npos) {
            break;  // an unknown suffix, or a bare "-"
        }
        return c;
    }
    throw Error("unknown OFF-Net variant '" + variant +
                "': expected an encoder b1, b2, b3, b4 or b5, optionally with an ablation suffix -s1, -s2, -s3 "
                "(encoder stages), -sum (no cross-attention) or -depth (RGB + depth), e.g. b2-s2");
}

NetConfig derive_net_config(const StateDict& state) {
    std::array<int, 4> depths{0, 0, 0, 0};
    auto scan = [&](const std::string& name) {
        // "block<K>.<N>.": K in 1..4, N decimal.
        if (name.size() < 9 || !starts_with(name, "block") || name[5] < '1' || name[5] > '4' || name[6] != '.') return;
        size_t end = name.find('.', 7);
        if (end == std::string::npos || end == 7 || end - 7 > 6) return;
        std::string digits = name.substr(7, end - 7);
        if (digits.find_first_not_of("0123456789") != std::string::npos) return;
        int k = name[5] - '1';
        depths[static_cast<size_t>(k)] = std::max(depths[static_cast<size_t>(k)], std::stoi(digits) + 1);
    };
    for (const auto& kv : state.tensors) scan(kv.first);
    for (const auto& kv : state.int64s) scan(kv.first);
    // An ablation variant of N < 4 stages has blocks in stages 1..N only (spec section 7).
    int stages = 0;
    while (stages < 4 && depths[size_t(stages)] > 0) ++stages;
    bool prefix = stages > 0;
    for (int i = stages; i < 4; ++i) prefix = prefix && depths[size_t(i)] == 0;
    const bool cross_attention = state.tensors.count("cam.fc.weight") || state.tensors.count("cam.fc.bias") ||
                                 state.int64s.count("cam.fc.weight");
    for (const auto& known : kVariants) {
        if (!prefix || !std::equal(depths.begin(), depths.begin() + stages, known.depths.begin())) continue;
        NetConfig c = with_stages(net_config_for_variant(known.name), stages);
        c.cross_attention = cross_attention;
        // Any entry of the depth stream's patch embedding (one missing is then named as missing).
        const auto depth_entry = [](const auto& entries) {
            return std::any_of(entries.begin(), entries.end(),
                               [](const auto& kv) { return starts_with(kv.first, "patch_embed1_depth."); });
        };
        c.depth_stream = depth_entry(state.tensors) || depth_entry(state.int64s);
        return c;
    }
    throw Error("checkpoint has transformer blocks per stage " + depths_string(depths) +
                " (from its 'blockK.N.' entries), which match none of the OFF-Net encoders b1 [2, 2, 2, 2], "
                "b2 [3, 4, 6, 3], b3 [3, 4, 18, 3], b4 [3, 8, 27, 3], b5 [3, 6, 40, 3], nor the first 1-3 "
                "stages of one (an ablation variant)");
}

EntryList expected_entries(const NetConfig& c) {
    EntryListBuilder b;
    const auto& E = c.dims;
    // Position attention modules of the published code: built, never called.
    for (int i = 0; i < 4; ++i) {
        const std::string p = "pam_" + std::to_string(i + 1);
        b.add(p + ".alpha", {1});
        b.conv(p + ".conv_b", E[i] / 8, E[i], 1);
        b.conv(p + ".conv_c", E[i] / 8, E[i], 1);
        b.conv(p + ".conv_d", E[i], E[i], 1);
    }
    if (c.cross_attention) b.linear("cam.fc", E[0], E[0]);
    for (int i = 0; i < c.stages; ++i) {
        const std::string p = "patch_embed" + std::to_string(i + 1);
        b.conv(p + ".proj", E[i], i == 0 ? 3 : E[i - 1], i == 0 ? 7 : 3);
        b.layer_norm(p + ".norm", E[i]);
    }
    if (c.depth_stream) {
        b.conv("patch_embed1_depth.proj", E[0], 1, 7);
        b.layer_norm("patch_embed1_depth.norm", E[0]);
    }
    for (int i = 0; i < c.stages; ++i) {
        const int64_t C = E[i], hidden = int64_t(E[i]) * c.mlp_ratio;
        for (int j = 0; j < c.depths[i]; ++j) {
            const std::string p = "block" + std::to_string(i + 1) + "." + std::to_string(j);
            b.layer_norm(p + ".norm1", C);
            b.linear(p + ".attn.q", C, C);
            b.linear(p + ".attn.kv", 2 * C, C);
            b.linear(p + ".attn.proj", C, C);
            if (c.sr_ratios[i] > 1) {
                b.conv(p + ".attn.sr", C, C, c.sr_ratios[i]);
                b.layer_norm(p + ".attn.norm", C);
            }
            b.layer_norm(p + ".norm2", C);
            b.linear(p + ".mlp.fc1", hidden, C);
            b.conv(p + ".mlp.dwconv.dwconv", hidden, 1, 3);
            b.linear(p + ".mlp.fc2", C, hidden);
        }
        b.layer_norm("norm" + std::to_string(i + 1), C);
    }
    // head.conv_seg: the mmseg base head's classifier over 128 channels, unused by this head.
    b.conv("head.conv_seg", c.num_classes, 128, 1);
    for (int i = c.stages - 1; i >= 0; --i)
        b.linear("head.linear_c" + std::to_string(i + 1) + ".proj", c.decoder_dim, E[i]);
    b.conv("head.linear_fuse.conv", c.decoder_dim, int64_t(c.stages) * c.decoder_dim, 1, /*bias=*/false);
    for (const char* s : {"weight", "bias", "running_mean", "running_var"})
        b.add(std::string("head.linear_fuse.bn.") + s, {c.decoder_dim});
    b.add("head.linear_fuse.bn.num_batches_tracked", {});
    b.conv("head.linear_pred", c.num_classes, c.decoder_dim, 1);
    return b.list;
}

bool is_ignored_entry(const std::string& name) {
    return starts_with(name, "pam_") || starts_with(name, "head.conv_seg.") || ends_with(name, ".num_batches_tracked");
}

bool is_int64_entry(const std::string& name) { return ends_with(name, "num_batches_tracked"); }

void validate_state_dict(const StateDict& state, const NetConfig& config) {
    std::vector<std::string> problems;
    std::map<std::string, std::vector<int64_t>> expected;
    for (const auto& [name, shape] : expected_entries(config)) {
        expected.emplace(name, shape);
        if (is_ignored_entry(name)) continue;
        auto t = state.tensors.find(name);
        if (t == state.tensors.end()) {
            if (state.int64s.count(name))
                problems.push_back("entry '" + name + "' is int64, expected float32");
            else
                problems.push_back("missing entry '" + name + "' (expected shape " + shape_to_string(shape) + ")");
        } else if (t->second.shape != shape) {
            problems.push_back("entry '" + name + "' has shape " + t->second.shape_str() + ", expected " +
                               shape_to_string(shape));
        }
    }
    // Unused entries are ignored only under the names the architecture defines (pam_1..4.*,
    // head.conv_seg.*, the BatchNorm counter): any other name is a different model.
    auto check_known = [&](const std::string& name, const std::vector<int64_t>& shape) {
        if (!expected.count(name))
            problems.push_back("unexpected entry '" + name + "' (shape " + shape_to_string(shape) + ")");
    };
    for (const auto& [name, t] : state.tensors) check_known(name, t.shape);
    for (const auto& kv : state.int64s) check_known(kv.first, state.int64_shape(kv.first));
    if (problems.empty()) return;

    std::string msg = "checkpoint does not match OFF-Net with a MiT-" + config.variant + " encoder" +
                      (config.stages < 4 ? " of " + std::to_string(config.stages) + " stages" : "") +
                      (config.cross_attention ? "" : " and no cross-attention") +
                      (config.depth_stream ? " and a depth stream" : "") + " (" + std::to_string(problems.size()) +
                      " problem" + (problems.size() > 1 ? "s" : "") + "): ";
    const size_t shown = std::min<size_t>(problems.size(), 10);
    for (size_t i = 0; i < shown; ++i) msg += (i ? "; " : "") + problems[i];
    if (shown < problems.size()) msg += "; and " + std::to_string(problems.size() - shown) + " more";
    throw Error(msg);
}

ModelInfo offnet_model_info(const NetConfig& config, const StateDict* state) {
    ModelInfo info;
    info.kind = ModelKind::OffNet;
    info.name =
        "OFF-Net (MiT-" + config.variant +
        (config.stages < 4 ? ", " + std::to_string(config.stages) + " encoder stage" + (config.stages > 1 ? "s" : "")
                           : "") +
        (config.cross_attention ? "" : ", streams summed, no cross-attention") +
        (config.depth_stream ? ", RGB + depth" : "") + ")";
    info.architecture = "offnet-" + config.id();
    info.short_name = config.id();
    info.family = "offnet";
    // The ablation rows by what they vary (eval's "paper ..." line): "OFF-Net 2 stages", "OFF-Net summed".
    info.paper_name =
        "OFF-Net" +
        (config.stages < 4 ? " " + std::to_string(config.stages) + (config.stages > 1 ? " stages" : " stage") : "") +
        (config.cross_attention ? "" : " summed") + (config.depth_stream ? " RGB + sparse depth" : "");
    info.second_input = config.depth_stream ? SecondInput::Depth : SecondInput::Normals;
    info.second_channels = config.second_channels();
    // Its paper rows are of sparse and dense depth (spec section 7): sparse, FuseNet's default.
    info.sparse_depth_by_default = config.depth_stream;
    info.size_multiple = 32;
    info.output_divisor = 4;
    info.num_classes = config.num_classes;
    info.parameters = state ? count_parameters(*state) : 0;
    // The paper's model and its ablation variants (spec sections 6 and 7).
    if (config.id() == "b2-depth") {
        info.paper_row = PaperRow{90.1, 76.7, 90.9, 83.2, 71.3};
        info.dense_depth_paper_row = PaperRow{86.4, 68.4, 92.3, 78.6, 64.8};
        info.dense_depth_paper_name = "OFF-Net RGB + dense depth";
    } else if (config.variant == "b2" && config.cross_attention && !config.depth_stream) {
        static constexpr PaperRow kByStages[4] = {{92.5, 80.1, 96.0, 87.3, 77.5},
                                                  {92.8, 81.1, 95.6, 87.7, 78.2},
                                                  {94.3, 87.1, 92.7, 89.8, 81.5},
                                                  {94.5, 86.6, 94.3, 90.3, 82.3}};
        info.paper_row = kByStages[config.stages - 1];
    } else if (config.id() == "b2-sum") {
        info.paper_row = PaperRow{94.1, 86.4, 92.7, 89.4, 80.9};
    }
    return info;
}

int64_t count_parameters(const StateDict& state) {
    int64_t n = 0;
    for (const auto& [name, t] : state.tensors)
        if (!ends_with(name, ".running_mean") && !ends_with(name, ".running_var")) n += shape_numel(t.shape);
    return n;  // int64 entries are BatchNorm batch counters: buffers, not parameters
}

int64_t count_entry_elements(const StateDict& state) {
    int64_t n = 0;
    for (const auto& kv : state.tensors) n += shape_numel(kv.second.shape);
    for (const auto& kv : state.int64s) n += static_cast<int64_t>(kv.second.size());
    return n;
}

}  // namespace offnet
