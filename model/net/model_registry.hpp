// What the library reads off a network's registry row (model_registry.cpp) besides the public
// identify/load functions: offnet validate's per-layer rows and the whole network's bar.
#pragma once
#include <vector>

#include "core/tensor_check.hpp"
#include "offnet/model.hpp"
#include "offnet/validation.hpp"

namespace offnet {

// One row per layer of the network `state` holds (the whole network's row is validate_network's).
std::vector<ValidationRow> validate_layers(Engine& engine, const StateDict& state, int width, int height,
                                           const ValidationOptions& options);
// The bar of the device logits against the literal CPU reference, fp32 or fp16 storage.
const check::Tolerance& network_logits_bar(const StateDict& state, bool fp16_storage);

}  // namespace offnet
