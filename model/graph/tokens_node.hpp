// A layout node (gpu::chw_to_tokens): an input image [1, C, H, W] as a token map [H*W, C_out],
// channels past C zero (a 3-channel image enters the vec4 convs as 4).
#pragma once
#include "model/graph/node_list.hpp"

namespace offnet::graph {

class TokensNode : public Node {
public:
    TokensNode(std::string label, std::string stage, int channels, int channels_out, TensorId in, TensorId out)
        : Node(std::move(label), std::move(stage)), channels_(channels), channels_out_(channels_out), in_(in),
          out_(out) {}
    std::vector<TensorId> reads() const override { return {in_}; }
    std::vector<TensorId> writes() const override { return {out_}; }
    void record(vk::CommandSequence& seq, const NodeBindings& t) const override;
    OpCost cost(const NodeBindings& t) const override;

private:
    int channels_, channels_out_;
    TensorId in_, out_;
};

}  // namespace offnet::graph
