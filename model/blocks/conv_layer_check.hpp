// offnet validate's per-layer row for the CNNs (SNE-RoadSeg, FuseNet): one conv layer with its
// real weights on a seeded random input of its real shape, the device's folded form (BatchNorm in
// the weights, residual and ReLU in the epilogue, upsampling or unpooling in the im2col) against
// the CPU reference's literal transform -> conv -> BatchNorm -> (+ shortcut) -> ReLU -> (+ the
// other stream's map, halved for a mean).
#pragma once
#include <string>

#include "model/blocks/device_conv.hpp"
#include "offnet/model.hpp"
#include "offnet/validation.hpp"

namespace offnet::blocks {

struct ConvLayerCheck {
    std::string conv, bn;        // entry prefixes; bn empty: no BatchNorm (a classifier)
    int in_h = 0, in_w = 0;      // stored input (pooled for Unpool2)
    ConvUse use;                 // as the network loads it: stride, padding, input, and its form rules
    int conv_h = 0, conv_w = 0;  // Unpool2: the unpooled size the conv sees
    bool residual = false, relu = true;
    // The stream fusion after the ReLU: + a second map, then halved for FuseNet's mean.
    bool post_add = false, post_mean = false;
    float eps = 1e-5f;
    // The size the conv sees: the stored input's, twice it for Upsample2, conv_h x conv_w for Unpool2.
    int seen_h() const;
    int seen_w() const;
};

// timing_repeats: ValidationOptions::timing_repeats (the row's device time is the best of them).
ValidationRow check_conv_layer(Engine& engine, const StateDict& state, const ConvLayerCheck& layer, uint32_t seed,
                               int timing_repeats);

}  // namespace offnet::blocks
