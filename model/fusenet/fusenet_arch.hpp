// FuseNet (fusenet-pytorch's FusenetGenerator, spec: docs/fusenet-spec.md): the block list every
// other file of this folder walks, the checkpoint entries it defines, and checks.
#pragma once
#include <string>
#include <vector>

#include "model/blocks/device_conv.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"

namespace offnet::fusenet {

constexpr float kBatchNormEps = 1e-5f;
// How FuseNet loads a conv (blocks::ConvUse, for blocks::choose_conv_form): Winograd F(4x4, 3x3) in
// the decoder only. In the encoder its rounding moves values between the 2x2 windows of the max-pools whose
// offsets the unpooling uses (the 96x64 parity failed with it, NMSE 3e-3); F(2x2)'s does not
// measurably. The decoder pools nothing. Read by the forward pass and by validate.
// `unpooled`: the conv reads its input max-unpooled (each decoder block's first).
blocks::ConvUse conv_use(bool decoder, bool unpooled);

// One CBR block: its convs' output channels, in order (each 3x3, pad 1, bias, then BN + ReLU;
// the last decoder block's last conv has neither).
struct Block {
    std::string prefix;  // "CBR3_RGB_ENC"
    int in = 0;
    std::vector<int> outs;
    std::string conv(size_t i) const { return prefix + "." + std::to_string(3 * i); }
    std::string bn(size_t i) const { return prefix + "." + std::to_string(3 * i + 1); }
};
// Encoder block k (1..5) of stream "RGB" or "DEPTH"; decoder block k (5..1). `labels` sizes the
// decoder's last conv.
Block encoder_block(const std::string& stream, int k);
Block decoder_block(int k, int labels);

EntryList expected_entries(int labels);
int labels_of(const StateDict& state);  // the decoder's last conv's output channels
bool looks_like_fusenet(const StateDict& state);
void validate_state_dict(const StateDict& state);
ModelInfo model_info(const StateDict& state);
StateDict random_state(int labels, uint32_t seed);

}  // namespace offnet::fusenet
