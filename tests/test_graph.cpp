// Networks as node lists (model/graph/): the buffer planner's liveness and reuse on small lists
// built here, its refusals, and the plans of the real networks' lists at 1280x704 (no device:
// planning is host-only). Whether a planned network computes the right thing is its parity tests'
// question (FuseNetParity, SneRoadSegParity).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "model/fusenet/fusenet_nodes.hpp"
#include "model/graph/buffer_plan.hpp"
#include "model/sne_roadseg/roadseg_nodes.hpp"
#include "offnet/error.hpp"

using namespace offnet;
using graph::kNoTensor;
using graph::NodeList;
using graph::TensorId;
using graph::TensorRole;

namespace {

// A node that only reads and writes (planning never records it).
class FakeNode : public graph::Node {
public:
    FakeNode(std::string label, std::vector<TensorId> reads, std::vector<TensorId> writes)
        : Node(label, label), reads_(std::move(reads)), writes_(std::move(writes)) {}
    std::vector<TensorId> reads() const override { return reads_; }
    std::vector<TensorId> writes() const override { return writes_; }
    void record(vk::CommandSequence&, const graph::NodeBindings&) const override {}

private:
    std::vector<TensorId> reads_, writes_;
};

TensorId tensor(NodeList& list, const std::string& name, int64_t floats, TensorRole role = TensorRole::Intermediate,
                gpu::Storage storage = gpu::Storage::F32) {
    return list.add_tensor({name, {floats}, storage, role});
}

// Each tensor's life [first write, last read] over the list, computed here from the nodes
// (independently of the planner): inputs from -1, outputs to the end; a slice counts as its map.
struct Life {
    int first, last;
};
std::vector<Life> lives(const NodeList& list) {
    const int n = static_cast<int>(list.nodes().size());
    std::vector<Life> life(list.tensors().size(), Life{n, -1});
    for (size_t t = 0; t < life.size(); ++t) {
        if (list.tensors()[t].role == TensorRole::Input) life[t].first = -1;
        if (list.tensors()[t].role == TensorRole::Output) life[t].last = n;
    }
    for (int i = 0; i < n; ++i) {
        for (TensorId t : list.nodes()[i]->reads()) life[list.owner(t)].last = std::max(life[list.owner(t)].last, i);
        for (TensorId t : list.nodes()[i]->writes()) life[list.owner(t)].first = std::min(life[list.owner(t)].first, i);
    }
    for (Life& l : life) l.last = std::max(l.last, l.first);
    return life;
}

// The planner's promises: every tensor a node touches has a buffer large enough and of its
// storage, and two tensors share one only when their lives do not overlap or one is written in
// place over the other (a chain of them).
void expect_valid_plan(const NodeList& list, const graph::BufferPlan& plan) {
    const std::vector<Life> life = lives(list);
    const auto chained = [&](TensorId a, TensorId b) {
        const auto root = [&](TensorId t) {
            while (list.tensor(t).in_place_of != kNoTensor) t = list.tensor(t).in_place_of;
            return t;
        };
        return root(a) == root(b);
    };
    for (size_t a = 0; a < life.size(); ++a) {
        const graph::TensorSpec& spec = list.tensors()[a];
        if (spec.slice_of != kNoTensor) {
            EXPECT_EQ(plan.buffer_of[a], plan.buffer_of[spec.slice_of]) << spec.name;
            continue;
        }
        if (life[a].first > life[a].last) continue;  // never touched
        ASSERT_GE(plan.buffer_of[a], 0) << spec.name;
        const graph::BufferPlan::Buffer& buf = plan.buffers[plan.buffer_of[a]];
        EXPECT_GE(buf.elements, spec.elements()) << spec.name;
        EXPECT_EQ(buf.storage, spec.storage) << spec.name;
        for (size_t b = a + 1; b < life.size(); ++b) {
            if (list.tensors()[b].slice_of != kNoTensor || plan.buffer_of[b] != plan.buffer_of[a]) continue;
            const bool overlap = life[a].first <= life[b].last && life[b].first <= life[a].last;
            EXPECT_TRUE(!overlap || chained(TensorId(a), TensorId(b)))
                << spec.name << " and " << list.tensors()[b].name << " share a buffer while both live";
        }
    }
}

// The most bytes alive at any one node (in-place chains counted once): no plan can use less.
double peak_live_bytes(const NodeList& list) {
    const std::vector<Life> life = lives(list);
    double peak = 0;
    for (int i = -1; i <= static_cast<int>(list.nodes().size()); ++i) {
        double live = 0;
        for (size_t t = 0; t < life.size(); ++t) {
            const graph::TensorSpec& s = list.tensors()[t];
            if (s.slice_of != kNoTensor || life[t].first > i || life[t].last < i) continue;
            // A tensor written in place over one still alive at i shares its bytes: count them once.
            bool counted_by_chain = false;
            if (s.in_place_of != kNoTensor) {
                const Life& prev = life[s.in_place_of];
                counted_by_chain = prev.first <= i && prev.last >= i;
            }
            if (!counted_by_chain) live += s.bytes();
        }
        peak = std::max(peak, live);
    }
    return peak;
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(BufferPlan, TensorsWhoseLivesDoNotOverlapShareABuffer) {
    // in -> a -> b -> c -> out, all 100 floats: a chain needs two buffers, which the input and
    // the output share too once nothing reads the input.
    NodeList list;
    const TensorId in = tensor(list, "in", 100, TensorRole::Input), a = tensor(list, "a", 100),
                   b = tensor(list, "b", 100), c = tensor(list, "c", 100),
                   out = tensor(list, "out", 100, TensorRole::Output);
    list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{a});
    list.add<FakeNode>("n1", std::vector<TensorId>{a}, std::vector<TensorId>{b});
    list.add<FakeNode>("n2", std::vector<TensorId>{b}, std::vector<TensorId>{c});
    list.add<FakeNode>("n3", std::vector<TensorId>{c}, std::vector<TensorId>{out});
    const graph::BufferPlan plan = graph::plan_buffers(list);
    expect_valid_plan(list, plan);
    EXPECT_EQ(plan.buffers.size(), 2u);
    EXPECT_EQ(plan.total_bytes(), 2 * 100 * 4.0);
    EXPECT_NE(plan.buffer_of[a], plan.buffer_of[b]);
    EXPECT_EQ(plan.buffer_of[a], plan.buffer_of[c]);
}

TEST(BufferPlan, ALargeTensorTakesTheBufferAndSmallerOnesFitInIt) {
    // A skip connection: `big` lives across two small tensors; a later large one reuses the first
    // large buffer rather than growing a small one.
    NodeList list;
    const TensorId in = tensor(list, "in", 10, TensorRole::Input), big = tensor(list, "big", 1000),
                   s1 = tensor(list, "s1", 10), s2 = tensor(list, "s2", 10), big2 = tensor(list, "big2", 1000),
                   out = tensor(list, "out", 10, TensorRole::Output);
    list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{big});
    list.add<FakeNode>("n1", std::vector<TensorId>{big}, std::vector<TensorId>{s1});
    list.add<FakeNode>("n2", std::vector<TensorId>{s1, big}, std::vector<TensorId>{s2});
    list.add<FakeNode>("n3", std::vector<TensorId>{s2}, std::vector<TensorId>{big2});
    list.add<FakeNode>("n4", std::vector<TensorId>{big2}, std::vector<TensorId>{out});
    const graph::BufferPlan plan = graph::plan_buffers(list);
    expect_valid_plan(list, plan);
    EXPECT_EQ(plan.buffer_of[big], plan.buffer_of[big2]);
    EXPECT_LE(plan.total_bytes(), (1000 + 3 * 10) * 4.0);
}

TEST(BufferPlan, InPlaceSharesTheBufferAndSlicesAreTheirMaps) {
    NodeList list;
    const TensorId in = tensor(list, "in", 64, TensorRole::Input);
    const TensorId x = list.add_tensor({"x", {16, 4}});
    const TensorId y = list.add_in_place("y", {16, 4}, x);
    const TensorId concat = list.add_tensor({"concat", {16, 8}, gpu::Storage::F32, TensorRole::Output});
    const TensorId left = list.add_slice("left", concat, 0, 4), right = list.add_slice("right", concat, 4, 4);
    list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{x});
    list.add<FakeNode>("n1", std::vector<TensorId>{x}, std::vector<TensorId>{y});
    list.add<FakeNode>("n2", std::vector<TensorId>{y}, std::vector<TensorId>{left});
    list.add<FakeNode>("n3", std::vector<TensorId>{left}, std::vector<TensorId>{right});
    const graph::BufferPlan plan = graph::plan_buffers(list);
    expect_valid_plan(list, plan);
    EXPECT_EQ(plan.buffer_of[x], plan.buffer_of[y]);
    EXPECT_EQ(plan.buffer_of[left], plan.buffer_of[concat]);
    EXPECT_EQ(plan.buffer_of[right], plan.buffer_of[concat]);
    EXPECT_NE(plan.buffer_of[concat], plan.buffer_of[y]) << "the output is written while y is read";
    EXPECT_EQ(list.tensor(right).channel_offset, 4);
}

TEST(BufferPlan, StoragesNeverShareABuffer) {
    NodeList list;
    const TensorId in = tensor(list, "in", 100, TensorRole::Input);
    const TensorId a = tensor(list, "a", 100, TensorRole::Intermediate, gpu::Storage::F16);
    const TensorId out = tensor(list, "out", 100, TensorRole::Output);
    list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{a});
    list.add<FakeNode>("n1", std::vector<TensorId>{a}, std::vector<TensorId>{out});
    const graph::BufferPlan plan = graph::plan_buffers(list);
    expect_valid_plan(list, plan);
    EXPECT_EQ(plan.buffer_of[in], plan.buffer_of[out]);
    EXPECT_NE(plan.buffer_of[a], plan.buffer_of[in]);
}

TEST(BufferPlan, AListThatCannotRunIsANamedError) {
    {
        NodeList list;
        const TensorId a = tensor(list, "never_written", 10), out = tensor(list, "out", 10, TensorRole::Output);
        list.add<FakeNode>("reader", std::vector<TensorId>{a}, std::vector<TensorId>{out});
        const std::string m = message_of([&] { graph::plan_buffers(list); });
        EXPECT_NE(m.find("'reader' reads tensor 'never_written' before any node writes it"), std::string::npos) << m;
    }
    {
        NodeList list;
        const TensorId in = tensor(list, "in", 10, TensorRole::Input), x = tensor(list, "x", 10);
        const TensorId y = list.add_in_place("y", {10}, x), out = tensor(list, "out", 10, TensorRole::Output);
        list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{x});
        list.add<FakeNode>("n1", std::vector<TensorId>{in}, std::vector<TensorId>{y});
        list.add<FakeNode>("n2", std::vector<TensorId>{x, y}, std::vector<TensorId>{out});
        const std::string m = message_of([&] { graph::plan_buffers(list); });
        EXPECT_NE(m.find("'y' overwrites 'x' in place, which a later node still reads"), std::string::npos) << m;
    }
    {
        NodeList list;
        const TensorId in = tensor(list, "in", 10, TensorRole::Input), a = tensor(list, "a", 10);
        tensor(list, "never_made", 10, TensorRole::Output);
        list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{a});
        const std::string m = message_of([&] { graph::plan_buffers(list); });
        EXPECT_NE(m.find("output 'never_made' is written by no node"), std::string::npos) << m;
    }
    {
        NodeList list;
        const TensorId in = tensor(list, "in", 10, TensorRole::Input), x = tensor(list, "x", 10);
        const TensorId y = list.add_in_place("y", {10}, x), z = list.add_in_place("z", {10}, x);
        const TensorId out = tensor(list, "out", 10, TensorRole::Output);
        list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{x});
        list.add<FakeNode>("n1", std::vector<TensorId>{x}, std::vector<TensorId>{y});
        list.add<FakeNode>("n2", std::vector<TensorId>{in}, std::vector<TensorId>{z});
        list.add<FakeNode>("n3", std::vector<TensorId>{y, z}, std::vector<TensorId>{out});
        const std::string m = message_of([&] { graph::plan_buffers(list); });
        EXPECT_NE(m.find("tensors 'y' and 'z' both overwrite 'x' in place"), std::string::npos) << m;
    }
    {
        // A concatenation read while one of its two parts is unwritten, and one never finished.
        NodeList list;
        const TensorId in = tensor(list, "in", 64, TensorRole::Input);
        const TensorId cat = list.add_tensor({"cat", {16, 8}});
        const TensorId left = list.add_slice("left", cat, 0, 4), right = list.add_slice("right", cat, 4, 4);
        const TensorId out = tensor(list, "out", 10, TensorRole::Output);
        list.add<FakeNode>("n0", std::vector<TensorId>{in}, std::vector<TensorId>{left});
        list.add<FakeNode>("early", std::vector<TensorId>{cat}, std::vector<TensorId>{out});
        list.add<FakeNode>("n2", std::vector<TensorId>{in}, std::vector<TensorId>{right});
        std::string m = message_of([&] { graph::plan_buffers(list); });
        EXPECT_NE(m.find("'early' reads channel 4 of 'cat' before any node writes it"), std::string::npos) << m;
        NodeList half;
        const TensorId hin = tensor(half, "in", 64, TensorRole::Input);
        const TensorId hcat = half.add_tensor({"cat", {16, 8}, gpu::Storage::F32, TensorRole::Output});
        const TensorId hleft = half.add_slice("left", hcat, 0, 4), hright = half.add_slice("right", hcat, 4, 4);
        half.add<FakeNode>("n0", std::vector<TensorId>{hin}, std::vector<TensorId>{hright});
        half.add<FakeNode>("n1", std::vector<TensorId>{hright}, std::vector<TensorId>{hleft});
        EXPECT_EQ(message_of([&] { graph::plan_buffers(half); }), "") << "both parts written: a valid list";
        NodeList part;
        const TensorId pin = tensor(part, "in", 64, TensorRole::Input);
        const TensorId pcat = part.add_tensor({"cat", {16, 8}, gpu::Storage::F32, TensorRole::Output});
        part.add_slice("left", pcat, 0, 4);
        const TensorId pright = part.add_slice("right", pcat, 4, 4);
        part.add<FakeNode>("n0", std::vector<TensorId>{pin}, std::vector<TensorId>{pright});
        m = message_of([&] { graph::plan_buffers(part); });
        EXPECT_NE(m.find("channel 0 of output 'cat' is written by no node"), std::string::npos) << m;
        // A slice read before its own channels are written, though its map's other part is.
        NodeList early;
        const TensorId ein = tensor(early, "in", 64, TensorRole::Input);
        const TensorId ecat = early.add_tensor({"cat", {16, 8}, gpu::Storage::F32, TensorRole::Output});
        const TensorId eleft = early.add_slice("left", ecat, 0, 4), eright = early.add_slice("right", ecat, 4, 4);
        early.add<FakeNode>("n0", std::vector<TensorId>{ein}, std::vector<TensorId>{eleft});
        early.add<FakeNode>("n1", std::vector<TensorId>{eright}, std::vector<TensorId>{eright});
        m = message_of([&] { graph::plan_buffers(early); });
        EXPECT_NE(m.find("'n1' reads channel 4 of 'cat' before any node writes it"), std::string::npos) << m;
    }
    NodeList list;
    const TensorId map = list.add_tensor({"map", {16, 8}});
    EXPECT_NE(message_of([&] { list.add_slice("s", map, 6, 4); }).find("slice 's' is not within the channels"),
              std::string::npos);
    EXPECT_NE(message_of([&] {
                  list.add_in_place("big", {16, 16}, map);
              }).find("larger than 'map'"),
              std::string::npos);
}

// The real lists at 1280x704 plan validly, within 20% of the bytes that are alive together at
// the busiest node (a lower bound for any plan, not always reachable with whole buffers: FuseNet's
// pool offsets live from the encoder to the decoder beside maps of every size).
TEST(BufferPlan, TheNetworksPlansAreValidAndNearTheirPeak) {
    struct Case {
        const char* name;
        NodeList list;
    };
    std::vector<Case> cases;
    cases.push_back({"FuseNet", fusenet::node_list(2, 1280, 704)});
    cases.push_back({"SNE-RoadSeg", roadseg::node_list(1280, 704, 3, gpu::Storage::F32)});
    cases.push_back({"SNE-RoadSeg fp16", roadseg::node_list(1280, 704, 3, gpu::Storage::F16)});
    for (const Case& c : cases) {
        const graph::BufferPlan plan = graph::plan_buffers(c.list);
        expect_valid_plan(c.list, plan);
        const double peak = peak_live_bytes(c.list);
        std::printf("[plan] %s at 1280x704: %zu tensors in %zu buffers, %.1f MiB (peak alive %.1f MiB)\n", c.name,
                    c.list.tensors().size(), plan.buffers.size(), plan.total_bytes() / 1048576.0, peak / 1048576.0);
        EXPECT_LE(plan.total_bytes(), 1.2 * peak) << c.name;
    }
}
