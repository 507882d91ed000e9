#include <cstdio>

#include "cli.hpp"
#include "offnet/device.hpp"
#include "report_json.hpp"

namespace offnet::cli {

int run_devices(const Args& args) {
    auto devices = list_devices();
    if (args.has("json")) {
        Json report = report_base("offnet-devices/1");
        report["devices"] = Json::array();
        for (const auto& d : devices) report["devices"].push_back(device_json(d));
        std::printf("%s\n", report.dump(2).c_str());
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
        // The limits the engine uses: clamped under OFFNET_DEVICE_LIMITS=minimum.
        std::printf("    max texel buffer elements: %u   int64: %s   limits: %s\n", d.max_texel_buffer_elements,
                    d.int64 ? "yes" : "no",
                    d.limits == "minimum" ? "minimum (OFFNET_DEVICE_LIMITS: Vulkan 1.1's required limits)" : "device");
        if (const std::string note = lavapipe_width_note(d); !note.empty()) std::printf("    note: %s\n", note.c_str());
    }
    return 0;
}

}  // namespace offnet::cli
