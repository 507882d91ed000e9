// offnet validate for SNE-RoadSeg / RoadSeg: one row per conv layer (blocks::check_conv_layer: the
// device's folded conv against the literal CPU layer, real weights, random input of the real
// shape), then the whole network's logits, device against the CPU reference.
#include "model/blocks/conv_layer_check.hpp"
#include "model/net/validation_row.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"

namespace offnet::roadseg {

std::vector<ValidationRow> validate_layers(Engine& engine, const StateDict& state, int width, int height) {
    std::vector<ValidationRow> rows;
    uint32_t seed = 1;
    for (const ConvLayer& l : conv_layers(width, height)) {
        blocks::ConvLayerCheck c;
        c.conv = l.conv;
        c.bn = l.bn;
        c.in_h = l.in_h;
        c.in_w = l.in_w;
        c.stride = l.stride;
        c.pad = l.pad;
        c.input = l.upsample ? blocks::LayerInput::Upsample2 : blocks::LayerInput::Plain;
        c.residual = l.residual;
        c.relu = l.relu;
        c.eps = kBatchNormEps;
        rows.push_back(blocks::check_conv_layer(engine, state, c, seed));
        seed += 3;
    }
    const ModelInfo info = model_info(state);
    const Tensor rgb = random_tensor({1, 3, height, width}, 101, 0.0f, 1.0f);
    const Tensor second = info.second_input == SecondInput::Depth
                              ? random_tensor({1, 1, height, width}, 102, 0.0f, 0.3f)
                              : random_tensor({1, 3, height, width}, 102, -1.0f, 1.0f);
    const Tensor got = make_device_model(engine, state, width, height, {})->forward(rgb, second);
    const Tensor want = make_cpu_model(state)->forward(rgb, second);
    // The PyTorch parity bar of tests/test_sne_roadseg.cpp.
    rows.push_back(validation_row("network.logits", got, want, tolerances::kCnnLogits));
    return rows;
}

}  // namespace offnet::roadseg
