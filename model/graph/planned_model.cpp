#include "model/graph/planned_model.hpp"

#include <algorithm>

#include "host/gpu_tensor.hpp"
#include "host/vk/command_sequence.hpp"
#include "model/blocks/device_conv.hpp"

namespace offnet::graph {

void PlannedModel::build(NodeList list, const StateDict& state) {
    list_ = std::move(list);
    plan_ = plan_buffers(list_);
    for (auto& node : list_.nodes()) {
        node->load(g_, state);
        bytes_ += static_cast<uint64_t>(node->weight_bytes());
    }
    allocate();
    record();
}

void PlannedModel::allocate() {
    for (const BufferPlan::Buffer& b : plan_.buffers) {
        buffers_.push_back(gpu::empty(g_, {b.elements}, b.name, b.storage));
        bytes_ += buffers_.back().buffer->size();
    }
    views_.resize(list_.tensors().size());
    for (size_t t = 0; t < views_.size(); ++t)
        if (plan_.buffer_of[t] >= 0)
            views_[t] =
                gpu::view_as(buffers_[plan_.buffer_of[t]], list_.tensor(list_.owner(static_cast<TensorId>(t))).shape);
    const auto& nodes = list_.nodes();
    if (std::any_of(nodes.begin(), nodes.end(), [](const auto& n) { return n->uses_winograd_scratch(); })) {
        winograd_ = blocks::winograd_scratch(g_, list_.winograd_width, list_.winograd_channels);
        bytes_ += winograd_.input.buffer->size() + winograd_.products.buffer->size();
    }
}

void PlannedModel::record() {
    const NodeBindings t{list_, views_, winograd_};
    seq_ = std::make_unique<vk::CommandSequence>(g_.ctx, g_.pipelines);
    vk::CommandSequence& s = *seq_;
    s.begin();
    const auto& nodes = list_.nodes();
    for (size_t i = 0; i < nodes.size(); ++i) {
        const Node& n = *nodes[i];
        n.record(s, t);
        const std::string& label = profile_ ? n.label() : n.stage();
        const OpCost c = n.cost(t);
        if (c.flops > 0) flops_[label] += c.flops;
        if (c.executed_flops > 0) executed_[label] += c.executed_flops;
        traffic_[label] += c.bytes;
        const bool stage_ends = i + 1 == nodes.size() || nodes[i + 1]->stage() != n.stage();
        if (profile_ || stage_ends) s.mark(label);
    }
    s.end();
}

void PlannedModel::upload(TensorId id, const Tensor& host) {
    gpu::upload_into(host, views_.at(static_cast<size_t>(id)));
}

void PlannedModel::run() { seq_->submit_and_wait(); }

Tensor PlannedModel::download_map(TensorId id) const { return gpu::download(tensor(id)); }

Tensor PlannedModel::tokens_to_chw(const Tensor& map, TensorId id, int h, int w, int channels) const {
    const int64_t hw = int64_t(h) * w, stride = map.shape.back(), offset = list_.tensor(id).channel_offset;
    Tensor out({1, channels, h, w});
    for (int c = 0; c < channels; ++c)
        for (int64_t p = 0; p < hw; ++p) out.data[c * hw + p] = map.data[p * stride + offset + c];
    return out;
}

}  // namespace offnet::graph
