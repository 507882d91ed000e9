#include "model/graph/node_checks.hpp"

namespace offnet::graph {

std::vector<ValidationRow> check_nodes(Engine& engine, const NodeList& list, const StateDict& state,
                                       int timing_repeats) {
    std::vector<ValidationRow> rows;
    uint32_t seed = 1;
    for (const auto& node : list.nodes()) {
        if (auto row = node->check(engine, state, seed, timing_repeats)) {
            rows.push_back(std::move(*row));
            seed += 3;
        }
    }
    return rows;
}

}  // namespace offnet::graph
