// OFF-Net's rows of offnet validate, one per op (the whole network's row is validate_network's).
#pragma once
#include <vector>

#include "offnet/model.hpp"
#include "offnet/validation.hpp"

namespace offnet {

std::vector<ValidationRow> offnet_validate_layers(Engine& engine, const StateDict& state, int width, int height,
                                                  const ValidationOptions& options);

}  // namespace offnet
