// Buffers for a node list by liveness: each tensor lives from the node that writes it to the last
// node that reads it (inputs from before the first node, outputs past the last); a tensor written
// in place shares its buffer with the one it overwrites. Tensors whose lives do not overlap share a
// buffer, which is sized by its largest tensor. Assignment is greedy by size (largest tensor
// first, into a buffer of its storage free for its whole life: the first made or the smallest,
// whichever plan is smaller), which keeps the few full-resolution maps in as few buffers as their
// overlaps allow.
#pragma once
#include <string>
#include <vector>

#include "model/graph/node_list.hpp"

namespace offnet::graph {

struct BufferPlan {
    struct Buffer {
        std::string name;  // its largest tensor's (the device allocation's name)
        int64_t elements = 0;
        gpu::Storage storage = gpu::Storage::F32;
        double bytes() const;
    };
    std::vector<Buffer> buffers;
    std::vector<int> buffer_of;  // per tensor (a slice: its map's; in place: its chain's); -1: its chain unused
    std::vector<int> first_write, last_read;  // per tensor but slices: node indices (-1 / nodes for inputs / outputs)
    double total_bytes() const { return total_bytes(buffers); }
    static double total_bytes(const std::vector<Buffer>& buffers);
};

// Throws offnet::Error naming the tensor for a list that cannot run: a tensor, or a channel of
// it, read before any node writes it (a map is written whole or by its channel slices); an output,
// or a channel of it, that no node writes; one overwritten in place while a later node still
// reads it; or two tensors in place over the same one. Lives are per map: a slice's reads and
// writes keep its whole map's buffer alive.
BufferPlan plan_buffers(const NodeList& list);

}  // namespace offnet::graph
