// FuseNet's implementations of offnet::Model (CPU reference, fusenet_cpu.cpp) and
// offnet::DeviceModel (Vulkan, fusenet_gpu.cpp: its node list, fusenet_nodes.hpp, planned).
#pragma once
#include <memory>
#include <vector>

#include "offnet/model.hpp"
#include "offnet/validation.hpp"

namespace offnet::fusenet {

std::unique_ptr<Model> make_cpu_model(const StateDict& state);
std::unique_ptr<DeviceModel> make_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options);

}  // namespace offnet::fusenet
