#include "model/graph/tokens_node.hpp"

#include "host/ops/gpu_ops.hpp"

namespace offnet::graph {

void TokensNode::record(vk::CommandSequence& seq, const NodeBindings& t) const {
    t.require_whole(in_, label(), "image");
    t.require_whole(out_, label(), "output");
    gpu::chw_to_tokens(seq, t[in_], channels_, channels_out_, t[out_]);
}

OpCost TokensNode::cost(const NodeBindings& t) const {
    OpCost c;
    c.bytes = t.bytes(in_) + t.bytes(out_);
    return c;
}

}  // namespace offnet::graph
