#include "model/graph/conv_node.hpp"

#include "model/blocks/conv_batchnorm.hpp"
#include "offnet/error.hpp"

namespace offnet::graph {

ConvNode::ConvNode(std::string stage, blocks::ConvLayerCheck layer, ConvWiring io, gpu::Storage weight_storage)
    : Node(layer.conv, std::move(stage)), layer_(std::move(layer)), io_(io), storage_(weight_storage) {
    layer_.residual = io_.residual != kNoTensor;
    layer_.post_add = io_.post_add != kNoTensor;
    layer_.post_mean = io_.post_mean;
    require(!io_.post_mean || layer_.post_add,
            "node list: conv '" + layer_.conv + "' takes a mean with no fusion input");
    require((io_.offsets != kNoTensor) == (layer_.use.input == blocks::LayerInput::Unpool2),
            "node list: conv '" + layer_.conv + "' reads an unpooled input exactly when it has window offsets");
}

std::vector<TensorId> ConvNode::reads() const {
    std::vector<TensorId> r{io_.in};
    for (TensorId t : {io_.residual, io_.post_add, io_.offsets})
        if (t != kNoTensor) r.push_back(t);
    return r;
}

void ConvNode::load(gpu::Gpu& g, const StateDict& state) {
    // A classifier (no BatchNorm) goes up as it is.
    const blocks::FoldedConv f =
        layer_.bn.empty()
            ? blocks::FoldedConv{state.tensors.at(layer_.conv + ".weight"), state.tensors.at(layer_.conv + ".bias")}
            : blocks::fold_conv_batchnorm(state, layer_.conv, layer_.bn, layer_.eps);
    conv_ = blocks::upload_conv(g, f, layer_.conv, storage_, layer_.use);
}

void ConvNode::record(vk::CommandSequence& seq, const NodeBindings& t) const {
    const blocks::ConvUse& use = layer_.use;
    // record_conv's size: the stored input's, but the unpooled one for Unpool2.
    const bool unpool = use.input == blocks::LayerInput::Unpool2;
    for (auto [id, operand] :
         {std::pair{io_.residual, "shortcut"}, {io_.post_add, "fusion input"}, {io_.offsets, "window offsets"}})
        if (id != kNoTensor) t.require_whole(id, label(), operand);
    gpu::Conv2dShape shape{conv_.cin,
                           unpool ? layer_.seen_h() : layer_.in_h,
                           unpool ? layer_.seen_w() : layer_.in_w,
                           conv_.cout,
                           conv_.kernel,
                           conv_.kernel,
                           use.stride,
                           use.stride,
                           use.pad,
                           use.pad,
                           1};
    shape.input_hwc = shape.output_hwc = true;
    const gpu::ConvEpilogue e{io_.residual != kNoTensor ? &t[io_.residual] : nullptr, layer_.relu,
                              io_.post_add != kNoTensor ? &t[io_.post_add] : nullptr, io_.post_mean};
    const blocks::ConvSource source{layer_.in_h, layer_.in_w, unpool ? &t[io_.offsets] : nullptr};
    blocks::record_conv(seq, conv_, shape, t[io_.in], t[io_.out], t.winograd, t.views(io_.in, io_.out), e, source);
}

OpCost ConvNode::cost(const NodeBindings& t) const {
    const int k = conv_.kernel, s = layer_.use.stride, p = layer_.use.pad;
    const int out_h = (layer_.seen_h() + 2 * p - k) / s + 1, out_w = (layer_.seen_w() + 2 * p - k) / s + 1;
    OpCost c;
    c.flops = 2.0 * out_h * out_w * conv_.real_cout * conv_.real_cin * k * k;
    c.executed_flops = blocks::executed_conv_flops(conv_, out_h, out_w);
    // Each tensor read or written once: input, output, weights, epilogue inputs (offsets aside).
    c.bytes = t.bytes(io_.in) + t.bytes(io_.out) + conv_.weight_bytes();
    if (io_.residual != kNoTensor) c.bytes += t.bytes(io_.residual);
    if (io_.post_add != kNoTensor) c.bytes += t.bytes(io_.post_add);
    return c;
}

std::optional<ValidationRow> ConvNode::check(Engine& engine, const StateDict& state, uint32_t seed,
                                             int timing_repeats) const {
    return blocks::check_conv_layer(engine, state, layer_, seed, timing_repeats);
}

}  // namespace offnet::graph
