// offnet validate's per-layer rows of a node list: each node's own check (its device op against its
// CPU reference), in execution order, seeded 1, 4, 7, ... The whole network's row is
// validate_network's, which runs the planned model against the network's literal CPU reference.
#pragma once
#include <vector>

#include "model/graph/node_list.hpp"

namespace offnet::graph {

std::vector<ValidationRow> check_nodes(Engine& engine, const NodeList& list, const StateDict& state,
                                       int timing_repeats);

}  // namespace offnet::graph
