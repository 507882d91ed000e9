// Engine: a Vulkan device opened for the networks and the sensor pipeline.
#include "model/net/engine_gpu.hpp"

namespace offnet {

Engine::Engine(const DeviceOptions& options) : gpu_(std::make_unique<gpu::Gpu>(options)) {}
Engine::~Engine() = default;
const DeviceInfo& Engine::device() const { return gpu_->ctx.info(); }
bool Engine::lost() const { return gpu_->ctx.lost(); }

gpu::Gpu& engine_gpu(Engine& engine) { return *engine.gpu_; }

}  // namespace offnet
