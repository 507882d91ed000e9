#include "model/sne_roadseg/roadseg_arch.hpp"

#include <cmath>

#include "model/blocks/cnn_checkpoint.hpp"
#include "offnet/error.hpp"

namespace offnet::roadseg {
namespace {

struct EntryBuilder {
    EntryList list;
    void add(const std::string& name, std::vector<int64_t> shape) { list.emplace_back(name, std::move(shape)); }
    void conv(const std::string& p, int64_t out, int64_t in, int64_t k, bool bias) {
        add(p + ".weight", {out, in, k, k});
        if (bias) add(p + ".bias", {out});
    }
    void bn(const std::string& p, int64_t c) {
        for (const char* s : {"weight", "bias", "running_mean", "running_var"}) add(p + "." + s, {c});
        add(p + ".num_batches_tracked", {});
    }
};

void encoder_entries(EntryBuilder& b, const std::string& enc, int in_channels) {
    b.conv(enc + "conv1", 64, in_channels, 7, false);
    b.bn(enc + "bn1", 64);
    for (int stage = 1; stage <= 4; ++stage)
        for (const Bottleneck& blk : stage_blocks(enc, stage)) {
            b.conv(blk.prefix + "conv1", blk.planes, blk.in, 1, false);
            b.bn(blk.prefix + "bn1", blk.planes);
            b.conv(blk.prefix + "conv2", blk.planes, blk.planes, 3, false);
            b.bn(blk.prefix + "bn2", blk.planes);
            b.conv(blk.prefix + "conv3", blk.out(), blk.planes, 1, false);
            b.bn(blk.prefix + "bn3", blk.out());
            if (blk.downsample) {
                b.conv(blk.prefix + "downsample.0", blk.out(), blk.in, 1, false);
                b.bn(blk.prefix + "downsample.1", blk.out());
            }
        }
}

}  // namespace

std::vector<Bottleneck> stage_blocks(const std::string& encoder, int stage) {
    std::vector<Bottleneck> out;
    const int i = stage - 1, planes = kStagePlanes[i];
    int in = stage == 1 ? 64 : 4 * kStagePlanes[i - 1];
    for (int j = 0; j < kStageBlocks[i]; ++j) {
        Bottleneck b;
        b.prefix = encoder + "layer" + std::to_string(stage) + "." + std::to_string(j) + ".";
        b.in = in;
        b.planes = planes;
        b.stride = j == 0 && stage > 1 ? 2 : 1;
        b.downsample = j == 0;
        out.push_back(b);
        in = b.out();
    }
    return out;
}

const std::vector<DecoderNode>& decoder_nodes() {
    static const std::vector<DecoderNode> nodes = {{1, 1}, {2, 1}, {3, 1}, {4, 1}, {1, 2},
                                                   {2, 2}, {3, 2}, {1, 3}, {2, 3}, {1, 4}};
    return nodes;
}

EntryList expected_entries(bool depth_input) {
    EntryBuilder b;
    encoder_entries(b, "encoder_another_", depth_input ? 1 : 3);
    encoder_entries(b, "encoder_rgb_", 3);
    for (const DecoderNode& n : decoder_nodes()) {
        const int c = kLevelChannels[n.level];
        b.conv(n.conv() + ".conv1", c, int64_t(c) * (n.index + 1), 3, true);
        b.bn(n.conv() + ".bn1", c);
        b.conv(n.conv() + ".conv2", c, c, 3, true);
        b.bn(n.conv() + ".bn2", c);
    }
    // up2_0..up2_3, up3_0..up3_2, up4_0, up4_1, up5_0: level L+1 -> L.
    for (int level = 1; level <= 4; ++level)
        for (int j = 0; j < kLevelNodes[level]; ++j) {
            const std::string p = "up" + std::to_string(level + 1) + "_" + std::to_string(j);
            b.conv(p + ".conv1", kLevelChannels[level], kLevelChannels[level + 1], 3, true);
            b.bn(p + ".bn1", kLevelChannels[level]);
        }
    b.conv("final.conv1", 2, 64, 3, true);
    b.bn("final.bn1", 2);
    return b.list;
}

bool looks_like_roadseg(const StateDict& state) {
    return state.tensors.count("encoder_rgb_conv1.weight") && state.tensors.count("encoder_another_conv1.weight");
}

bool has_depth_input(const StateDict& state) {
    auto it = state.tensors.find("encoder_another_conv1.weight");
    return it != state.tensors.end() && it->second.rank() == 4 && it->second.shape[1] == 1;
}

void validate_state_dict(const StateDict& state, bool depth_input) {
    blocks::validate_cnn_entries(state, expected_entries(depth_input),
                                 depth_input ? "RoadSeg (depth input)" : "SNE-RoadSeg");
}

ModelInfo model_info(const StateDict& state) {
    ModelInfo info;
    const bool depth = has_depth_input(state);
    info.kind = depth ? ModelKind::RoadSegDepth : ModelKind::SneRoadSeg;
    info.name = depth ? "RoadSeg (depth input)" : "SNE-RoadSeg";
    info.architecture = depth ? "roadseg-depth" : "sne-roadseg";
    info.short_name = info.architecture;
    info.family = info.architecture;
    info.paper_name = info.name;
    info.kitti_sne_masks_up = !depth;
    info.second_input = depth ? SecondInput::Depth : SecondInput::Normals;
    info.second_channels = depth ? 1 : 3;
    info.size_multiple = 32;
    info.output_divisor = 1;
    info.num_classes = 2;
    info.parameters = count_parameters(state);
    if (!depth) info.paper_row = PaperRow{93.8, 86.7, 92.7, 89.6, 81.2};
    return info;
}

StateDict random_state(bool depth_input, uint32_t seed) {
    // Benchmarks and validate only (blocks::random_cnn_state's scales).
    return blocks::random_cnn_state(expected_entries(depth_input), seed, 3.0, "bn3.weight");
}

double forward_flops(int width, int height) {
    double macs = 0;
    auto conv = [&](double cout, double cin, double k, double oh, double ow) { macs += cout * cin * k * k * oh * ow; };
    for (int e = 0; e < 2; ++e) {
        conv(64, 3, 7, height / 2.0, width / 2.0);  // (the depth variant's 1-channel stem: 0.1% less)
        for (int stage = 1; stage <= 4; ++stage) {
            const double scale = std::pow(2.0, stage + 1);
            const double oh = height / scale, ow = width / scale;
            for (const Bottleneck& b : stage_blocks("", stage)) {
                const double in_scale = b.stride == 2 ? 2.0 : 1.0;
                conv(b.planes, b.in, 1, oh * in_scale, ow * in_scale);
                conv(b.planes, b.planes, 3, oh, ow);
                conv(b.out(), b.planes, 1, oh, ow);
                if (b.downsample) conv(b.out(), b.in, 1, oh, ow);
            }
        }
    }
    for (const DecoderNode& n : decoder_nodes()) {
        const double c = kLevelChannels[n.level], s = std::pow(2.0, n.level);
        conv(c, c * (n.index + 1), 3, height / s, width / s);
        conv(c, c, 3, height / s, width / s);
        conv(c, kLevelChannels[n.level + 1], 3, height / s, width / s);  // its upsample layer
    }
    conv(2, 64, 3, height, width);
    return 2.0 * macs;
}

}  // namespace offnet::roadseg
