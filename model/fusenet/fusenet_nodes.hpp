// FuseNet as a node list (graph::NodeList), the one description its device model runs and its
// offnet validate rows check. The literal CPU reference (fusenet_cpu.cpp) does not read it, so
// parity still checks the list.
#pragma once
#include "model/graph/node_list.hpp"

namespace offnet::fusenet {

// Tensor ids of the list's inputs and output.
struct NodeListIo {
    graph::TensorId rgb = graph::kNoTensor, depth = graph::kNoTensor;  // [1, 3, H, W], [1, 1, H, W]
    graph::TensorId logits = graph::kNoTensor;                         // tokens [H*W, labels rounded up to 4]
};

// The network for `labels` classes at width x height (multiples of 16): both encoders stage by
// stage (the depth block, its pool, then the RGB block whose last conv writes the mean fusion in
// place over the depth block's output, then its pool with indices), and the decoder, whose
// blocks' first convs read the unpooled map.
graph::NodeList node_list(int labels, int width, int height, NodeListIo* io = nullptr);

}  // namespace offnet::fusenet
