#include <cstdio>

#include "cli.hpp"
#include "offnet/device.hpp"

namespace offnet::cli {

int run_devices(const Args& args) {
    auto devices = list_devices();
    if (args.has("json")) {
        std::printf("[\n");
        for (size_t i = 0; i < devices.size(); ++i) {
            const auto& d = devices[i];
            std::printf(
                "  {\"index\": %d, \"name\": \"%s\", \"type\": \"%s\", \"driver\": \"%s\", \"api_version\": \"%s\", "
                "\"subgroup_size\": %u, \"max_shared_memory_bytes\": %u, \"max_storage_buffer_range\": %llu, "
                "\"fp16_arithmetic\": %s, \"fp16_storage\": %s}%s\n",
                d.index, d.name.c_str(), d.type.c_str(), d.driver.c_str(), d.api_version.c_str(), d.subgroup_size,
                d.max_shared_memory_bytes, static_cast<unsigned long long>(d.max_storage_buffer_range),
                d.fp16_arithmetic ? "true" : "false", d.fp16_storage ? "true" : "false",
                i + 1 < devices.size() ? "," : "");
        }
        std::printf("]\n");
        return 0;
    }
    for (const auto& d : devices) {
        std::printf("[%d] %s\n", d.index, d.name.c_str());
        std::printf("    type: %s   driver: %s   Vulkan %s\n", d.type.c_str(), d.driver.c_str(), d.api_version.c_str());
        std::printf(
            "    subgroup size: %u   shared memory: %u bytes   max storage buffer range: %llu bytes (%.0f MiB)\n",
            d.subgroup_size, d.max_shared_memory_bytes, static_cast<unsigned long long>(d.max_storage_buffer_range),
            d.max_storage_buffer_range / 1048576.0);
        std::printf("    fp16 arithmetic: %s   fp16 storage: %s   max workgroup invocations: %u\n",
                    d.fp16_arithmetic ? "yes" : "no", d.fp16_storage ? "yes" : "no", d.max_workgroup_invocations);
    }
    return 0;
}

}  // namespace offnet::cli
