#include "model/graph/buffer_plan.hpp"

#include <algorithm>
#include <map>

#include "offnet/error.hpp"

namespace offnet::graph {
namespace {

// The tensor whose buffer `id` takes: the start of its in-place chain.
TensorId root_of(const NodeList& list, TensorId id) {
    while (list.tensor(id).in_place_of != kNoTensor) id = list.tensor(id).in_place_of;
    return id;
}

// Which channels of each tensor the nodes so far have written: a map written whole, or channel
// slices of it (a concatenation's parts), so that a read of channels no node wrote yet is caught.
class WrittenChannels {
public:
    explicit WrittenChannels(const NodeList& list) : list_(list), whole_(list.tensors().size(), false) {
        for (size_t t = 0; t < whole_.size(); ++t) {
            const TensorSpec& spec = list.tensors()[t];
            if (spec.role == TensorRole::Input) whole_[t] = true;
            if (spec.slice_of != kNoTensor) slices_[spec.slice_of].push_back(static_cast<TensorId>(t));
        }
    }
    void write(TensorId t) { whole_[static_cast<size_t>(t)] = true; }
    // The first channel of `t` not written yet, or -1 when all are: written whole, or its channels
    // covered by written slices of its map (a slice's channels in its map's numbering).
    int64_t first_unwritten(TensorId t) const {
        const TensorSpec& spec = list_.tensor(t);
        const TensorId map = spec.slice_of != kNoTensor ? spec.slice_of : t;
        if (whole_[static_cast<size_t>(t)] || whole_[static_cast<size_t>(map)]) return -1;
        const auto it = slices_.find(map);
        if (it == slices_.end() || spec.shape.size() != 2) return 0;
        const int64_t begin = spec.slice_of != kNoTensor ? spec.channel_offset : 0, end = begin + spec.shape[1];
        std::vector<bool> covered(static_cast<size_t>(end - begin), false);
        for (TensorId slice : it->second) {
            if (!whole_[static_cast<size_t>(slice)]) continue;
            const TensorSpec& part = list_.tensor(slice);
            for (int64_t c = std::max(begin, int64_t(part.channel_offset));
                 c < std::min(end, int64_t(part.channel_offset) + part.shape[1]); ++c)
                covered[static_cast<size_t>(c - begin)] = true;
        }
        const auto gap = std::find(covered.begin(), covered.end(), false);
        return gap == covered.end() ? -1 : begin + (gap - covered.begin());
    }

private:
    const NodeList& list_;
    std::vector<bool> whole_;
    std::map<TensorId, std::vector<TensorId>> slices_;  // per map
};

// Each tensor's first writer and last reader (a slice's are its map's), checking that every read
// follows the writes of all its channels and that nothing reads a tensor after it is overwritten
// in place.
void find_lives(const NodeList& list, BufferPlan& plan) {
    const int n_tensors = static_cast<int>(list.tensors().size());
    const int n_nodes = static_cast<int>(list.nodes().size());
    plan.first_write.assign(n_tensors, n_nodes);
    plan.last_read.assign(n_tensors, -1);
    for (int t = 0; t < n_tensors; ++t) {
        if (list.tensor(t).role == TensorRole::Input) plan.first_write[t] = -1;
        if (list.tensor(t).role == TensorRole::Output) plan.last_read[t] = n_nodes;
    }
    WrittenChannels written(list);
    for (int i = 0; i < n_nodes; ++i) {
        const Node& node = *list.nodes()[i];
        for (TensorId read : node.reads()) {
            const TensorId t = list.owner(read);
            require(plan.first_write[t] < i, "node list: '" + node.label() + "' reads tensor '" +
                                                 list.tensor(read).name + "' before any node writes it");
            if (const int64_t c = written.first_unwritten(read); c >= 0)
                throw Error("node list: '" + node.label() + "' reads channel " + std::to_string(c) + " of '" +
                            list.tensor(t).name + "' before any node writes it");
            plan.last_read[t] = std::max(plan.last_read[t], i);
        }
        for (TensorId w : node.writes()) {
            const TensorId t = list.owner(w);
            plan.first_write[t] = std::min(plan.first_write[t], i);
            written.write(w);
        }
    }
    std::vector<TensorId> overwritten_by(n_tensors, kNoTensor);
    for (int t = 0; t < n_tensors; ++t) {
        if (list.tensor(t).role == TensorRole::Output) {
            require(plan.first_write[t] < n_nodes,
                    "node list: output '" + list.tensor(t).name + "' is written by no node");
            if (const int64_t c = written.first_unwritten(t); c >= 0)
                throw Error("node list: channel " + std::to_string(c) + " of output '" + list.tensor(t).name +
                            "' is written by no node");
        }
        const TensorId over = list.tensor(t).in_place_of;
        if (over == kNoTensor) continue;
        if (overwritten_by[over] != kNoTensor)
            throw Error("node list: tensors '" + list.tensor(overwritten_by[over]).name + "' and '" +
                        list.tensor(t).name + "' both overwrite '" + list.tensor(over).name + "' in place");
        overwritten_by[over] = t;
        require(plan.last_read[over] <= plan.first_write[t], "node list: tensor '" + list.tensor(t).name +
                                                                 "' overwrites '" + list.tensor(over).name +
                                                                 "' in place, which a later node still reads");
    }
}

// Tensors that share a buffer by construction (an in-place chain): alive [first, last].
struct Group {
    int64_t elements = 0;
    gpu::Storage storage = gpu::Storage::F32;
    int first = 0, last = 0;
    bool used = false;
};

// Per tensor: its chain's group at the chain's root (unused elsewhere).
std::vector<Group> find_groups(const NodeList& list, const BufferPlan& plan) {
    const int n_nodes = static_cast<int>(list.nodes().size());
    std::vector<Group> groups(list.tensors().size());
    for (size_t t = 0; t < groups.size(); ++t) {
        const TensorSpec& spec = list.tensors()[t];
        const bool touched = plan.first_write[t] < n_nodes || plan.last_read[t] >= 0;
        if (!touched || spec.slice_of != kNoTensor) continue;
        Group& g = groups[root_of(list, static_cast<TensorId>(t))];
        const int last = std::max(plan.last_read[t], plan.first_write[t]);  // written, never read: one node
        if (!g.used) g = {0, spec.storage, plan.first_write[t], last, true};
        g.elements = std::max(g.elements, spec.elements());
        g.first = std::min(g.first, plan.first_write[t]);
        g.last = std::max(g.last, last);
    }
    return groups;
}

struct Assignment {
    std::vector<BufferPlan::Buffer> buffers;
    std::vector<int> buffer_of_group;  // per group root
};

// Greedy by size: the largest group first, into a buffer of its storage free for its whole life
// (`best_fit`: the smallest such; else the first made), or a new one of its size.
Assignment assign(const NodeList& list, const std::vector<Group>& groups, bool best_fit) {
    std::vector<int> order;
    for (size_t t = 0; t < groups.size(); ++t)
        if (groups[t].used) order.push_back(static_cast<int>(t));
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return groups[a].elements > groups[b].elements; });
    const auto overlaps = [&](int a, int b) {
        return groups[a].first <= groups[b].last && groups[b].first <= groups[a].last;
    };
    Assignment out;
    out.buffer_of_group.assign(groups.size(), -1);
    std::vector<std::vector<int>> held;  // per buffer: the groups it holds
    for (int gi : order) {
        int chosen = -1;
        for (size_t b = 0; b < out.buffers.size(); ++b) {
            if (out.buffers[b].storage != groups[gi].storage) continue;
            if (chosen >= 0 && (!best_fit || out.buffers[b].elements >= out.buffers[chosen].elements)) continue;
            if (std::none_of(held[b].begin(), held[b].end(), [&](int o) { return overlaps(gi, o); }))
                chosen = static_cast<int>(b);
        }
        if (chosen < 0) {
            chosen = static_cast<int>(out.buffers.size());
            out.buffers.push_back({list.tensor(gi).name, groups[gi].elements, groups[gi].storage});
            held.emplace_back();
        }
        held[chosen].push_back(gi);
        out.buffer_of_group[gi] = chosen;
    }
    return out;
}

}  // namespace

double BufferPlan::Buffer::bytes() const { return double(elements) * gpu::element_bytes(storage); }

double BufferPlan::total_bytes(const std::vector<Buffer>& buffers) {
    double b = 0;
    for (const Buffer& x : buffers) b += x.bytes();
    return b;
}

BufferPlan plan_buffers(const NodeList& list) {
    BufferPlan plan;
    find_lives(list, plan);
    const std::vector<Group> groups = find_groups(list, plan);
    // Neither fit wins everywhere (FuseNet's long-lived pool offsets favour first fit, SNE-RoadSeg's
    // levels best fit): the smaller of the two.
    Assignment first = assign(list, groups, false), best = assign(list, groups, true);
    Assignment& chosen = BufferPlan::total_bytes(best.buffers) < BufferPlan::total_bytes(first.buffers) ? best : first;
    plan.buffers = std::move(chosen.buffers);
    plan.buffer_of.assign(list.tensors().size(), -1);
    for (size_t t = 0; t < plan.buffer_of.size(); ++t) {
        const TensorId root = root_of(list, list.owner(static_cast<TensorId>(t)));
        if (groups[root].used) plan.buffer_of[t] = chosen.buffer_of_group[root];
    }
    return plan;
}

}  // namespace offnet::graph
