// SNE-RoadSeg's implementations of offnet::Model (CPU reference, roadseg_cpu.cpp) and
// offnet::DeviceModel (Vulkan, roadseg_gpu.cpp: its node list, roadseg_nodes.hpp, planned).
#pragma once
#include <memory>

#include "offnet/model.hpp"
#include "offnet/validation.hpp"

namespace offnet::roadseg {

std::unique_ptr<Model> make_cpu_model(const StateDict& state);
std::unique_ptr<DeviceModel> make_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options);

}  // namespace offnet::roadseg
