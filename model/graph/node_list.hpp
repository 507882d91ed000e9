// A network as data: the tensors it passes between ops and the nodes (ops) that read and write
// them, in execution order. A network's folder builds its list from the checkpoint and the size
// (e.g. fusenet_nodes.cpp); one planner (planned_model.hpp) then gives the tensors buffers by
// liveness, uploads each node's weights in its op's layout, records the command sequence, adds up
// each node's FLOPs and bytes under its profile label, and runs each node's own check for
// `offnet validate`. A tensor is an id into the list; its buffer is the planner's business.
#pragma once
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/validation.hpp"

namespace offnet::vk {
class CommandSequence;
}

namespace offnet::graph {

using TensorId = int;
constexpr TensorId kNoTensor = -1;

// Input: written from the host before each run (its buffer is free for others once its last
// reader ran, so every run uploads it again); Output: read back after the run, its buffer kept
// to the end. Intermediate: lives from the node that writes it to the last that reads it.
enum class TensorRole { Input, Intermediate, Output };

struct TensorSpec {
    std::string name;
    std::vector<int64_t> shape;  // as the ops view it, e.g. a token map [h*w, C]
    gpu::Storage storage = gpu::Storage::F32;
    TensorRole role = TensorRole::Intermediate;
    // Written in place over this earlier tensor (same buffer), which this tensor's writer must be
    // the last to read (the planner checks it); kNoTensor: a buffer of its own.
    TensorId in_place_of = kNoTensor;
    // A channel slice of a token map: channels [channel_offset, channel_offset + shape[1]) of each
    // pixel of `slice_of` [pixels, C] (a concatenation's part). It has no buffer of its own; its
    // reads and writes are its token map's.
    TensorId slice_of = kNoTensor;
    int channel_offset = 0;
    int64_t elements() const;
    double bytes() const;  // as stored
};

class NodeList;

// The GpuTensor behind each TensorId (a slice: its whole token map, which views() then narrows),
// and the Winograd scratch every Winograd conv shares.
struct NodeBindings {
    const NodeList& list;
    const std::vector<gpu::GpuTensor>& tensors;
    const gpu::WinogradScratch& winograd;
    const gpu::GpuTensor& operator[](TensorId id) const { return tensors.at(static_cast<size_t>(id)); }
    double bytes(TensorId id) const;  // the tensor's own bytes as stored (a slice's part only)
    // Error unless `id` is a whole token map: for the operands an op binds whole (an epilogue's
    // shortcut or fusion input, pooling offsets), which a slice would read at the wrong stride.
    void require_whole(TensorId id, const std::string& node, const char* operand) const;
    // The channel stride and offset of `in` and `out` where either is a slice (0: dense).
    gpu::ConvViews views(TensorId in, TensorId out) const;
};

// What a node's run costs, from the shapes it dispatches (offnet bench's GFLOP/s and GB/s).
struct OpCost {
    double flops = 0;           // the op's own arithmetic, on its real channels
    double executed_flops = 0;  // what its form executes (padded channels, Winograd tiles)
    double bytes = 0;           // each tensor read or written once, weights included
};

class Node {
public:
    // `label`: the profile label (offnet bench --profile, stage_variants); `stage`: the coarser
    // label its time goes under when profiling is off.
    Node(std::string label, std::string stage) : label_(std::move(label)), stage_(std::move(stage)) {}
    virtual ~Node() = default;
    const std::string& label() const { return label_; }
    const std::string& stage() const { return stage_; }

    virtual std::vector<TensorId> reads() const = 0;
    virtual std::vector<TensorId> writes() const = 0;
    // Uploads the node's weights in its op's layout (folded, padded, transformed), once.
    virtual void load(gpu::Gpu& /*g*/, const StateDict& /*state*/) {}
    virtual double weight_bytes() const { return 0; }
    virtual bool uses_winograd_scratch() const { return false; }
    virtual void record(vk::CommandSequence& seq, const NodeBindings& t) const = 0;
    virtual OpCost cost(const NodeBindings& /*t*/) const { return {}; }
    // offnet validate's row for this node: its device op against its own CPU reference, on seeded
    // inputs of the node's shapes and its real weights; nullopt for nodes with no row (layout
    // moves, pools, which the whole network's row covers).
    virtual std::optional<ValidationRow> check(Engine& /*engine*/, const StateDict& /*state*/, uint32_t /*seed*/,
                                               int /*timing_repeats*/) const {
        return std::nullopt;
    }

private:
    std::string label_, stage_;
};

class NodeList {
public:
    TensorId add_tensor(TensorSpec spec);
    // A tensor written in place over `over` (see TensorSpec::in_place_of), of its own shape.
    TensorId add_in_place(const std::string& name, std::vector<int64_t> shape, TensorId over);
    // Channels [offset, offset + channels) of token map `of` [pixels, C].
    TensorId add_slice(const std::string& name, TensorId of, int offset, int channels);
    // The tensor whose buffer `id` is part of: `id`, or for a slice its token map's.
    TensorId owner(TensorId id) const;
    template <class N, class... Args>
    N& add(Args&&... args) {
        auto n = std::make_unique<N>(std::forward<Args>(args)...);
        N& ref = *n;
        nodes_.push_back(std::move(n));
        return ref;
    }
    const TensorSpec& tensor(TensorId id) const { return tensors_.at(static_cast<size_t>(id)); }
    const std::vector<TensorSpec>& tensors() const { return tensors_; }
    const std::vector<std::unique_ptr<Node>>& nodes() const { return nodes_; }
    std::vector<std::unique_ptr<Node>>& nodes() { return nodes_; }

    // Winograd scratch: one tile row of a map this wide with at most this many channels.
    int winograd_width = 0, winograd_channels = 0;

private:
    std::vector<TensorSpec> tensors_;
    std::vector<std::unique_ptr<Node>> nodes_;
};

}  // namespace offnet::graph
