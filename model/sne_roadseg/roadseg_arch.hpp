// SNE-RoadSeg / RoadSeg (RoadSeg-152) architecture (spec: docs/sne-roadseg-spec.md): the stages,
// blocks and decoder nodes that the node list (roadseg_nodes.cpp) and the CPU reference walk, the
// checkpoint entries it defines, and checks.
#pragma once
#include <string>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"

namespace offnet::roadseg {

// ResNet-152 stages: blocks, bottleneck width p (output 4p), stride of the first block.
constexpr int kStageBlocks[4] = {3, 8, 36, 3};
constexpr int kStagePlanes[4] = {64, 128, 256, 512};
// Channels of decoder level L (1..5) at H / 2^L: the stem's 64, then each stage's output.
constexpr int kLevelChannels[6] = {0, 64, 256, 512, 1024, 2048};
// Nodes x_{L}_{1..} per decoder level (L = 1..4): 4, 3, 2, 1; their concat has (nodes + 1)
// slots of kLevelChannels[L] (x_L_0, ..., then the upsampled input).
constexpr int kLevelNodes[5] = {0, 4, 3, 2, 1};
constexpr float kBatchNormEps = 1e-5f;

struct Bottleneck {
    std::string prefix;  // "encoder_rgb_layer2.0."
    int in = 0, planes = 0, stride = 1;
    bool downsample = false;
    int out() const { return 4 * planes; }
};
// The blocks of stage (1..4) of one encoder ("encoder_rgb_" or "encoder_another_").
std::vector<Bottleneck> stage_blocks(const std::string& encoder, int stage);

// Decoder node x_{level}_{index} (index >= 1), in the published evaluation order.
struct DecoderNode {
    int level, index;
    std::string name() const { return "x" + std::to_string(level) + "_" + std::to_string(index); }
    std::string conv() const { return "conv" + std::to_string(level) + "_" + std::to_string(index); }
    // The upsample layer feeding it: up{level+1}_{index-1}, from x_{level+1}_{index-1}.
    std::string up() const { return "up" + std::to_string(level + 1) + "_" + std::to_string(index - 1); }
};
const std::vector<DecoderNode>& decoder_nodes();

// Every entry of the published state_dict, in order, with shapes (spec section 5); depth_input
// gives encoder_another_conv1.weight 64x1x7x7.
EntryList expected_entries(bool depth_input);
// Error naming each missing, wrongly shaped or unexpected entry.
void validate_state_dict(const StateDict& state, bool depth_input);
// True when the entries look like RoadSeg at all (the registry's detection).
bool looks_like_roadseg(const StateDict& state);
bool has_depth_input(const StateDict& state);  // encoder_another_conv1.weight has one input channel
ModelInfo model_info(const StateDict& state);
StateDict random_state(bool depth_input, uint32_t seed);

// Whether the 3x3 convs of encoder stage `stage` (1..4) may take a Winograd form: stages 1 and 2
// only. At 1/16 and 1/32 of the input (stages 3, 4) their 2.4 and 9.4 MB weights serve few pixels:
// Winograd's 16/9 of them cost 158 MB over both encoders for 1.6 s at 1280x704, memory that the
// upsample layers up4 and up5 turn into ~6 s within the 2 GiB bar (docs/benchmarks.md).
constexpr bool encoder_winograd_allowed(int stage) { return stage <= 2; }

// FLOPs (2 per multiply-add) of every conv at height x width.
double forward_flops(int width, int height);

}  // namespace offnet::roadseg
