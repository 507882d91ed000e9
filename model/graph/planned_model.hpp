// The planner: a device model run from a node list. build() plans the list's buffers by liveness
// (plan_buffers), uploads each node's weights, allocates the planned buffers and the Winograd
// scratch where a node needs it, and records one command sequence. Its accounting (what
// RecordedDeviceModel reports to offnet bench) comes from the nodes: each node's cost under its
// profile label, or under its stage's label with profiling off (one timestamp per stage then).
// A network's device model derives from it and adds only its inputs and its readback.
#pragma once
#include "model/blocks/recorded_model.hpp"
#include "model/graph/buffer_plan.hpp"
#include "model/graph/node_list.hpp"

namespace offnet::graph {

class PlannedModel : public blocks::RecordedDeviceModel {
public:
    const BufferPlan& plan() const { return plan_; }
    const NodeList& nodes() const { return list_; }

protected:
    PlannedModel(gpu::Gpu& g, bool profile) : g_(g), profile_(profile) {}
    void build(NodeList list, const StateDict& state);
    const gpu::GpuTensor& tensor(TensorId id) const { return views_.at(static_cast<size_t>(id)); }
    void upload(TensorId id, const Tensor& host);
    void run();
    // A token map [h*w, C4] (or a slice of one) read back as [1, channels, h, w]: its first
    // `channels` channels.
    Tensor download_tokens(TensorId id, int h, int w, int channels) const {
        return tokens_to_chw(download_map(id), id, h, w, channels);
    }
    // The whole token map behind `id` (a slice's map), once for all the slices read from it.
    Tensor download_map(TensorId id) const;
    // download_tokens of `id` from `map`, download_map's copy of its token map.
    Tensor tokens_to_chw(const Tensor& map, TensorId id, int h, int w, int channels) const;

private:
    void allocate();
    void record();

    gpu::Gpu& g_;
    bool profile_;
    NodeList list_;
    BufferPlan plan_;
    std::vector<gpu::GpuTensor> buffers_, views_;  // per buffer; per tensor (its view of its buffer)
    gpu::WinogradScratch winograd_;
};

}  // namespace offnet::graph
