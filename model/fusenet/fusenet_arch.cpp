#include "model/fusenet/fusenet_arch.hpp"

#include <cmath>

#include "model/blocks/cnn_checkpoint.hpp"
#include "offnet/error.hpp"

namespace offnet::fusenet {
namespace {

const std::string kLastConv = "CBR1_RGB_DEC.3";

}  // namespace

Block encoder_block(const std::string& stream, int k) {
    static const int in[6] = {0, 3, 64, 128, 256, 512};
    static const std::vector<int> outs[6] = {
        {}, {64, 64}, {128, 128}, {256, 256, 256}, {512, 512, 512}, {512, 512, 512}};
    return {"CBR" + std::to_string(k) + "_" + stream + "_ENC", k == 1 && stream == "DEPTH" ? 1 : in[k], outs[k]};
}

blocks::ConvUse conv_use(bool decoder, bool unpooled) {
    blocks::ConvUse use;
    use.input = unpooled ? blocks::LayerInput::Unpool2 : blocks::LayerInput::Plain;
    use.f43_allowed = decoder;
    return use;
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
    require(labels >= 1, "checkpoint does not match FuseNet: missing entry '" + kLastConv +
                             ".weight' (the classifier, labels x 64 x 3 x 3)");
    blocks::validate_cnn_entries(state, expected_entries(labels), "FuseNet");
}

ModelInfo model_info(const StateDict& state) {
    ModelInfo info;
    info.kind = ModelKind::FuseNet;
    info.name = "FuseNet";
    info.architecture = "fusenet";
    info.short_name = "fusenet";
    info.family = "fusenet";
    info.paper_name = "FuseNet";
    info.fp16_storage = false;  // its pooling indices and fused epilogues are float32-only
    info.sparse_depth_by_default = true;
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
    // Benchmarks and validate only (blocks::random_cnn_state's scales).
    return blocks::random_cnn_state(expected_entries(labels), seed, 6.0);
}

}  // namespace offnet::fusenet
