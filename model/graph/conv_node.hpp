// A conv node: one (BatchNorm-folded) conv in its device form (blocks::DeviceConv, chosen per
// device at load), reading its input stored, x2 upsampled or max-unpooled, with its epilogue
// (shortcut add, ReLU, the stream fusion's add or mean). Token maps [h*w, C4] in and out.
#pragma once
#include "model/blocks/conv_layer_check.hpp"
#include "model/blocks/device_conv.hpp"
#include "model/graph/node_list.hpp"

namespace offnet::graph {

struct ConvWiring {
    TensorId in = kNoTensor, out = kNoTensor;
    TensorId residual = kNoTensor;  // added before the ReLU
    TensorId post_add = kNoTensor;  // added after the ReLU (the stream fusion)
    bool post_mean = false;         // post_add, then halve (FuseNet's mean fusion)
    TensorId offsets = kNoTensor;   // LayerInput::Unpool2: maxpool2x2_indices' window offsets
};

class ConvNode : public Node {
public:
    // `layer`: the conv as offnet validate checks it (entries, stored input size, ConvUse, ReLU);
    // its label is the conv's entry prefix.
    ConvNode(std::string stage, blocks::ConvLayerCheck layer, ConvWiring io,
             gpu::Storage weight_storage = gpu::Storage::F32);
    std::vector<TensorId> reads() const override;
    std::vector<TensorId> writes() const override { return {io_.out}; }
    void load(gpu::Gpu& g, const StateDict& state) override;
    double weight_bytes() const override { return conv_.weight_bytes(); }
    bool uses_winograd_scratch() const override { return conv_.form != blocks::ConvForm::ImplicitGemm; }
    void record(vk::CommandSequence& seq, const NodeBindings& t) const override;
    OpCost cost(const NodeBindings& t) const override;
    std::optional<ValidationRow> check(Engine& engine, const StateDict& state, uint32_t seed,
                                       int timing_repeats) const override;

private:
    blocks::ConvLayerCheck layer_;
    ConvWiring io_;
    gpu::Storage storage_;
    blocks::DeviceConv conv_;  // after load()
};

}  // namespace offnet::graph
