// FuseNet's 2x2 max-pool that also records each maximum's window offset (gpu::maxpool2x2_indices):
// token map [h*w, C] -> pooled [(h/2)*(w/2), C] and offsets [(h/2)*(w/2), C/4] (2 bits each).
#pragma once
#include "model/graph/node_list.hpp"

namespace offnet::graph {

class MaxPoolIndicesNode : public Node {
public:
    MaxPoolIndicesNode(std::string label, std::string stage, int channels, int in_h, int in_w, TensorId in,
                       TensorId pooled, TensorId offsets)
        : Node(std::move(label), std::move(stage)), channels_(channels), in_h_(in_h), in_w_(in_w), in_(in),
          pooled_(pooled), offsets_(offsets) {}
    std::vector<TensorId> reads() const override { return {in_}; }
    std::vector<TensorId> writes() const override { return {pooled_, offsets_}; }
    void record(vk::CommandSequence& seq, const NodeBindings& t) const override;
    OpCost cost(const NodeBindings& t) const override;

private:
    int channels_, in_h_, in_w_;
    TensorId in_, pooled_, offsets_;
};

}  // namespace offnet::graph
