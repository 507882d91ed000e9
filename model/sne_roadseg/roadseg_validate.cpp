// offnet validate for SNE-RoadSeg / RoadSeg: one row per conv layer (blocks::check_conv_layer: the
// device's folded conv against the literal CPU layer, real weights, random input of the real
// shape). The whole network's row is validate_network's. Under fp16 storage there are no layer rows:
// the device folds BatchNorm into the weights before rounding them to binary16, the reference
// would round the unfolded ones, so a single layer has no reference of the same inputs; the
// whole network's fp16 row (its parity bar) covers them.
#include "model/blocks/conv_layer_check.hpp"
#include "model/net/validation_row.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"

namespace offnet::roadseg {

std::vector<ValidationRow> validate_layers(Engine& engine, const StateDict& state, int width, int height,
                                           const ValidationOptions& options) {
    std::vector<ValidationRow> rows;
    if (options.fp16_storage) return rows;
    uint32_t seed = 1;
    for (const ConvLayer& l : conv_layers(width, height)) {
        blocks::ConvLayerCheck c;
        c.conv = l.conv;
        c.bn = l.bn;
        c.in_h = l.in_h;
        c.in_w = l.in_w;
        c.use.stride = l.stride;
        c.use.pad = l.pad;
        c.use.input = l.upsample ? blocks::LayerInput::Upsample2 : blocks::LayerInput::Plain;
        c.residual = l.residual;
        c.relu = l.relu;
        c.use.winograd_allowed = l.winograd_allowed;
        c.eps = kBatchNormEps;
        rows.push_back(blocks::check_conv_layer(engine, state, c, seed, options.timing_repeats));
        seed += 3;
    }
    return rows;
}

}  // namespace offnet::roadseg
