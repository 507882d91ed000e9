#include "model/graph/maxpool_indices_node.hpp"

#include "host/ops/gpu_ops.hpp"

namespace offnet::graph {

void MaxPoolIndicesNode::record(vk::CommandSequence& seq, const NodeBindings& t) const {
    for (auto [id, operand] : {std::pair{in_, "input"}, {pooled_, "output"}, {offsets_, "window offsets"}})
        t.require_whole(id, label(), operand);
    gpu::maxpool2x2_indices(seq, t[in_], channels_, in_h_, in_w_, t[pooled_], t[offsets_]);
}

OpCost MaxPoolIndicesNode::cost(const NodeBindings& t) const {
    OpCost c;
    c.bytes = t.bytes(in_) + t.bytes(pooled_) + t.bytes(offsets_);
    return c;
}

}  // namespace offnet::graph
