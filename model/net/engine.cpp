// Engine: a Vulkan device opened for the networks and the sensor pipeline.
#include "host/gpu_tensor.hpp"
#include "offnet/model.hpp"

namespace offnet {

Engine::Engine(const DeviceOptions& options) : gpu_(std::make_unique<gpu::Gpu>(options)) {}
Engine::~Engine() = default;
const DeviceInfo& Engine::device() const { return gpu_->ctx.info(); }
gpu::Gpu& Engine::gpu() { return *gpu_; }
bool Engine::lost() const { return gpu_->ctx.lost(); }

}  // namespace offnet
