// The maps OFF-Net's decoder head reads, one a stage, shared by the device pass
// (gpu_network.cpp) and validate's decoder-head row (model/net/validation.cpp), so that the two
// cannot size them differently.
#pragma once
#include <array>

#include "offnet/net_config.hpp"

namespace offnet {

struct DecoderMapSize {
    int h = 0, w = 0;
};

// Stage i (0-based) of a width x height network is (height / 4 >> i) x (width / 4 >> i). A stage
// an ablation variant lacks (i >= cfg.stages) enters as one pixel of zeros: its bilinear
// upsampling adds 0 everywhere, as the absent term of the published head.
inline std::array<DecoderMapSize, 4> decoder_input_sizes(const NetConfig& cfg, int width, int height) {
    std::array<DecoderMapSize, 4> sizes;
    for (int i = 0; i < 4; ++i)
        sizes[i] = i < cfg.stages ? DecoderMapSize{(height / 4) >> i, (width / 4) >> i} : DecoderMapSize{1, 1};
    return sizes;
}

}  // namespace offnet
