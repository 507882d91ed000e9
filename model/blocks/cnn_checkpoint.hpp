// Checkpoint checks and seeded random weights shared by the CNNs (SNE-RoadSeg, FuseNet): their
// state_dicts are convs (+ bias) and BatchNorms, every entry used but the BN batch counters.
#pragma once
#include <string>

#include "offnet/checkpoint.hpp"
#include "offnet/net_config.hpp"

namespace offnet::blocks {

// Exactly the `expected` entries with their shapes (`*.num_batches_tracked` may be absent), no
// other; otherwise an Error naming `model` and up to ten problems (missing, misshapen, int64
// where float32 is expected, unexpected).
void validate_cnn_entries(const StateDict& state, const EntryList& expected, const std::string& model);

// Seeded random weights for `expected`, for benchmarks and validate (the parity goldens calibrate
// their BatchNorm statistics in PyTorch instead): convs U(+-sqrt(conv_gain / fan_in)), biases and
// BN betas U(-0.1, 0.1), BN gammas U(0.5, 1.5) (U(0.1, 0.3) for entries ending in
// `small_gamma_suffix`, a residual branch's last BN), running means U(-0.1, 0.1), variances
// U(0.8, 1.25), batch counters 100.
StateDict random_cnn_state(const EntryList& expected, uint32_t seed, double conv_gain,
                           const std::string& small_gamma_suffix = "");

}  // namespace offnet::blocks
