// The engine's device objects, for the library's own code (networks, sensor pipeline, validate,
// kernel benchmarks) and the tests: not part of the public API (offnet/model.hpp keeps gpu::Gpu
// opaque, and the symbol is hidden in the shared library).
#pragma once
#include "host/gpu_tensor.hpp"
#include "offnet/model.hpp"

namespace offnet {

gpu::Gpu& engine_gpu(Engine& engine);

}  // namespace offnet
