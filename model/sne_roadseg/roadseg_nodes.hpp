// SNE-RoadSeg / RoadSeg as a node list (graph::NodeList), the one description its device model
// runs and its offnet validate rows check. The literal CPU reference (roadseg_cpu.cpp) does not
// read it, so parity still checks the list.
#pragma once
#include "model/graph/node_list.hpp"

namespace offnet::roadseg {

// Tensor ids of the list's inputs, output and decoder nodes.
struct NodeListIo {
    graph::TensorId rgb = graph::kNoTensor, second = graph::kNoTensor;  // [1, 3, H, W], [1, C, H, W]
    graph::TensorId logits = graph::kNoTensor;                          // tokens [H*W, 4]
    // x[L][j]: node x_L_j (L = 1..5, j = 0..kLevelNodes[L]), a slice of level L's concat; kept to
    // the end of the run (features).
    graph::TensorId x[6][5] = {};
};

// The network at width x height (multiples of 32) with a `second_channels` second input (3:
// surface normals; 1: depth), activations in `storage`. Concatenations are channel slices of one
// token map per decoder level L, [x_L_0 | x_L_1 | ... | x_L_n | slot] (n + 1 slots of C_L
// channels): node x_L_j's upsample layer writes slot j, its first conv reads slots 0..j, its
// second conv overwrites slot j (the upsampled map is dead by then). The upsample layers never
// store the upsampled map: their conv reads the x2 align_corners interpolation (conv2d_upsample2).
// The stems' and every stage's fusion (+ the other stream after the ReLU) is its last conv's
// epilogue.
graph::NodeList node_list(int width, int height, int second_channels, gpu::Storage storage, NodeListIo* io = nullptr);

}  // namespace offnet::roadseg
