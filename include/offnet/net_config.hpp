// OFF-Net architecture hyper-parameters (spec section 2) and the checks that tie a checkpoint to
// them: the variant (MiT-b1..b5) is read off the checkpoint's block counts, and the checkpoint must
// hold exactly the entries, with exactly the shapes, that the variant's architecture defines.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct NetConfig {
    std::string variant;          // the encoder: "b1" .. "b5"
    std::array<int, 4> depths{};  // transformer blocks per stage (0 past `stages`)
    // The paper's ablation variants (spec section 7, scripts/torch_models/torch_offnet.py): the first `stages`
    // encoder stages only, the head concatenating [c_stages, .., c1]; without cross_attention
    // there is no cam.fc, c1 is the RGB stream and stage 2 reads the streams' sum.
    int stages = 4;
    bool cross_attention = true;
    // The input table's "RGB + depth": the second stream is a 1-channel depth map with its own
    // stage-1 patch embedding (patch_embed1_depth), block1 and norm1 shared.
    bool depth_stream = false;
    std::array<int, 4> dims{64, 128, 320, 512};
    std::array<int, 4> heads{1, 2, 5, 8};
    std::array<int, 4> sr_ratios{8, 4, 2, 1};
    int mlp_ratio = 4;
    int decoder_dim = 256;  // head.linear_c*.proj output channels
    int num_classes = 2;

    // "b2"; an ablation variant "b2-s2" (2 stages), "b2-sum" (no cross-attention) or "b2-depth".
    int second_channels() const { return depth_stream ? 1 : 3; }
    std::string id() const;
};

// "b1".."b5" (a "mit_" prefix is accepted), or one with an ablation suffix: "-s1", "-s2", "-s3"
// (encoder stages), "-sum" (no cross-attention) or "-depth" (RGB + depth); anything else is an Error.
NetConfig net_config_for_variant(const std::string& variant);
// The ablation variants of the paper's two tables (spec section 7), of its MiT-b2 encoder.
std::vector<std::string> ablation_variants();

// Counts the `blockK.N.` entries of each stage and matches the depths against b1..b5 (the
// first N stages of one, for an N-stage checkpoint); cam.fc's presence gives cross_attention,
// patch_embed1_depth's the depth stream.
NetConfig derive_net_config(const StateDict& state);

using EntryList = std::vector<std::pair<std::string, std::vector<int64_t>>>;

// Every entry of the published checkpoint's state_dict for this config, in state_dict order, with
// its shape (0-dim entries have an empty shape). Includes the unused entries (pam_*,
// head.conv_seg.*, num_batches_tracked), as the spec's state_dict_mit_b*.txt lists do.
EntryList expected_entries(const NetConfig& config);

// Entries the forward pass never uses: pam_*, head.conv_seg.*, *.num_batches_tracked.
bool is_ignored_entry(const std::string& name);
// Entries stored as int64 in a checkpoint (the BatchNorm batch counter); all others are float32.
bool is_int64_entry(const std::string& name);

// Throws an Error naming each missing used entry, wrongly shaped or typed entry, and unexpected
// entry (with expected vs actual shape). Ignored entries may be present or absent.
void validate_state_dict(const StateDict& state, const NetConfig& config);

// Learnable parameters: every entry except the BatchNorm buffers (running_mean, running_var,
// num_batches_tracked); unused pam_* and head.conv_seg.* count. MiT-b2 gives 25,209,608 (the
// paper's 25.2M).
int64_t count_parameters(const StateDict& state);
// Elements over every entry, buffers included (MiT-b2: 25,210,121).
int64_t count_entry_elements(const StateDict& state);

}  // namespace offnet
OFFNET_PUBLIC_END
