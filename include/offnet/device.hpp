// Device discovery and selection (public, Vulkan-free API).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace offnet {

struct DeviceInfo {
    int index = 0;
    std::string name;
    std::string type;            // "discrete", "integrated", "virtual", "cpu", "other"
    std::string driver;          // driver name + info (VK 1.2 driver properties)
    std::string api_version;     // e.g. "1.3.230"
    uint32_t subgroup_size = 0;
    uint32_t max_shared_memory_bytes = 0;
    uint64_t max_storage_buffer_range = 0;
    uint32_t max_workgroup_invocations = 0;
    bool fp16_arithmetic = false;   // shaderFloat16
    bool fp16_storage = false;      // storageBuffer16BitAccess
};

std::vector<DeviceInfo> list_devices();

// Options for opening a device. `selector`: "" = default choice (first discrete GPU, else
// integrated, else any other, lavapipe last), a decimal index into list_devices(), or a
// case-insensitive substring of the device name. Unknown selector -> offnet::Error.
struct DeviceOptions {
    std::string selector;
    bool validation = false;  // Vulkan validation layers; also on when OFFNET_VALIDATE=1
};

}  // namespace offnet
