// A max-pool node (gpu::maxpool2d): token map [h*w, C] (or a slice of one) -> [out_h*out_w, C].
#pragma once
#include "host/ops/gpu_ops.hpp"
#include "model/graph/node_list.hpp"

namespace offnet::graph {

class MaxPoolNode : public Node {
public:
    MaxPoolNode(std::string label, std::string stage, gpu::MaxPoolShape shape, TensorId in, TensorId out)
        : Node(std::move(label), std::move(stage)), shape_(shape), in_(in), out_(out) {}
    std::vector<TensorId> reads() const override { return {in_}; }
    std::vector<TensorId> writes() const override { return {out_}; }
    void record(vk::CommandSequence& seq, const NodeBindings& t) const override;
    OpCost cost(const NodeBindings& t) const override;

private:
    gpu::MaxPoolShape shape_;
    TensorId in_, out_;
};

}  // namespace offnet::graph
