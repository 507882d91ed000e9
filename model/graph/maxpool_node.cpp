#include "model/graph/maxpool_node.hpp"

#include "offnet/error.hpp"

namespace offnet::graph {

void MaxPoolNode::record(vk::CommandSequence& seq, const NodeBindings& t) const {
    gpu::MaxPoolShape shape = shape_;
    const gpu::ConvViews v = t.views(in_, out_);  // a slice input: its token map's stride
    require(v.out_stride == 0, "node list: max-pool '" + label() + "' cannot write a slice");
    shape.in_stride = v.in_stride;
    shape.in_offset = v.in_offset;
    gpu::maxpool2d(seq, shape, t[in_], t[out_]);
}

OpCost MaxPoolNode::cost(const NodeBindings& t) const {
    OpCost c;
    c.bytes = t.bytes(in_) + t.bytes(out_);
    return c;
}

}  // namespace offnet::graph
