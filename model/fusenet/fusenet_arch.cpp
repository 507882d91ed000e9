#include "model/fusenet/fusenet_arch.hpp"

#include <cmath>
#include <map>
#include <random>

#include "offnet/error.hpp"

namespace offnet::fusenet {
namespace {

bool ends_with(const std::string& s, const std::string& e) {
    return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}
const std::string kLastConv = "CBR1_RGB_DEC.3";

}  // namespace

Block encoder_block(const std::string& stream, int k) {
    static const int in[6] = {0, 3, 64, 128, 256, 512};
    static const std::vector<int> outs[6] = {{}, {64, 64}, {128, 128}, {256, 256, 256}, {512, 512, 512}, {512, 512, 512}};
    return {"CBR" + std::to_string(k) + "_" + stream + "_ENC", k == 1 && stream == "DEPTH" ? 1 : in[k], outs[k]};
}

Block decoder_block(int k, int labels) {
    switch (k) {
        case 5: return {"CBR5_RGB_DEC", 512, {512, 512, 512}};
        case 4: return {"CBR4_RGB_DEC", 512, {512, 512, 256}};
        case 3: return {"CBR3_RGB_DEC", 256, {256, 256, 128}};
        case 2: return {"CBR2_RGB_DEC", 128, {128, 64}};
        default: return {"CBR1_RGB_DEC", 64, {64, labels}};
    }
}

EntryList expected_entries(int labels) {
    EntryList list;
    auto add_block = [&](const Block& b) {
        int in = b.in;
        for (size_t i = 0; i < b.outs.size(); ++i) {
            list.emplace_back(b.conv(i) + ".weight", std::vector<int64_t>{b.outs[i], in, 3, 3});
            list.emplace_back(b.conv(i) + ".bias", std::vector<int64_t>{b.outs[i]});
            if (b.conv(i) != kLastConv) {
                for (const char* s : {"weight", "bias", "running_mean", "running_var"})
                    list.emplace_back(b.bn(i) + "." + s, std::vector<int64_t>{b.outs[i]});
                list.emplace_back(b.bn(i) + ".num_batches_tracked", std::vector<int64_t>{});
            }
            in = b.outs[i];
        }
    };
    for (const char* stream : {"RGB", "DEPTH"})
        for (int k = 1; k <= 5; ++k) add_block(encoder_block(stream, k));
    for (int k = 5; k >= 1; --k) add_block(decoder_block(k, labels));
    return list;
}

bool looks_like_fusenet(const StateDict& state) {
    return state.tensors.count("CBR1_RGB_ENC.0.weight") && state.tensors.count("CBR1_DEPTH_ENC.0.weight");
}

int labels_of(const StateDict& state) {
    auto it = state.tensors.find(kLastConv + ".weight");
    return it != state.tensors.end() && it->second.rank() == 4 ? static_cast<int>(it->second.shape[0]) : 0;
}

void validate_state_dict(const StateDict& state) {
    const int labels = labels_of(state);
    std::vector<std::string> problems;
    if (labels < 1) problems.push_back("missing entry '" + kLastConv + ".weight' (the classifier, labels x 64 x 3 x 3)");
    std::map<std::string, std::vector<int64_t>> expected;
    for (const auto& [name, shape] : expected_entries(std::max(labels, 1))) {
        expected.emplace(name, shape);
        if (ends_with(name, "num_batches_tracked")) continue;  // unused; may be absent
        auto t = state.tensors.find(name);
        if (t == state.tensors.end())
            problems.push_back(state.int64s.count(name) ? "entry '" + name + "' is int64, expected float32"
                                                        : "missing entry '" + name + "' (expected shape " +
                                                              shape_to_string(shape) + ")");
        else if (t->second.shape != shape)
            problems.push_back("entry '" + name + "' has shape " + t->second.shape_str() + ", expected " +
                               shape_to_string(shape));
    }
    for (const auto& [name, t] : state.tensors)
        if (!expected.count(name)) problems.push_back("unexpected entry '" + name + "' (shape " + t.shape_str() + ")");
    for (const auto& kv : state.int64s)
        if (!expected.count(kv.first)) problems.push_back("unexpected entry '" + kv.first + "'");
    if (problems.empty()) return;
    std::string msg = "checkpoint does not match FuseNet (" + std::to_string(problems.size()) + " problem" +
                      (problems.size() > 1 ? "s" : "") + "): ";
    const size_t shown = std::min<size_t>(problems.size(), 10);
    for (size_t i = 0; i < shown; ++i) msg += (i ? "; " : "") + problems[i];
    if (shown < problems.size()) msg += "; and " + std::to_string(problems.size() - shown) + " more";
    throw Error(msg);
}

ModelInfo model_info(const StateDict& state) {
    ModelInfo info;
    info.kind = ModelKind::FuseNet;
    info.name = "FuseNet";
    info.architecture = "fusenet";
    info.second_input = SecondInput::Depth;
    info.second_channels = 1;
    info.size_multiple = 16;
    info.output_divisor = 1;
    info.num_classes = labels_of(state);
    info.parameters = count_parameters(state);
    if (info.num_classes == 2) info.paper_row = PaperRow{87.4, 74.5, 85.2, 79.5, 66.0};
    return info;
}

StateDict random_state(int labels, uint32_t seed) {
    // Benchmarks and validate only (the parity goldens calibrate BN statistics in PyTorch):
    // convs U(+-sqrt(6/fan_in)) (ReLU gain), BN near identity.
    StateDict st;
    std::mt19937 rng(seed);
    auto fill = [&](Tensor& t, float lo, float hi) {
        std::uniform_real_distribution<float> d(lo, hi);
        for (auto& v : t.data) v = d(rng);
    };
    for (const auto& [name, shape] : expected_entries(labels)) {
        if (ends_with(name, "num_batches_tracked")) {
            st.int64s[name] = {100};
            st.int64_shapes[name] = shape;
            continue;
        }
        Tensor t(shape);
        if (ends_with(name, "running_mean"))
            fill(t, -0.1f, 0.1f);
        else if (ends_with(name, "running_var"))
            fill(t, 0.8f, 1.25f);
        else if (shape.size() == 1 && ends_with(name, ".weight"))
            fill(t, 0.5f, 1.5f);
        else if (shape.size() == 1)
            fill(t, -0.1f, 0.1f);
        else {
            const float bound = static_cast<float>(std::sqrt(6.0 / (double(shape[1]) * shape[2] * shape[3])));
            fill(t, -bound, bound);
        }
        st.tensors[name] = std::move(t);
    }
    return st;
}

}  // namespace offnet::fusenet
