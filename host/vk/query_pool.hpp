// TimestampQueryPool: GPU timestamps around recorded stages; results in milliseconds.
#pragma once
#include <vulkan/vulkan.h>

#include <string>
#include <vector>

namespace offnet::vk {

class VulkanContext;

class TimestampQueryPool {
public:
    TimestampQueryPool(VulkanContext& ctx, uint32_t capacity);
    ~TimestampQueryPool();
    TimestampQueryPool(const TimestampQueryPool&) = delete;
    TimestampQueryPool& operator=(const TimestampQueryPool&) = delete;

    // Writes a timestamp after all earlier work in `cmd`; returns its slot, or -1 when full/unsupported.
    int write(VkCommandBuffer cmd);
    void reset(VkCommandBuffer cmd);  // record a reset of all slots (start of a recording)
    uint32_t used() const { return used_; }
    // Milliseconds of each slot since slot 0 (after the submission finished).
    std::vector<double> read_ms() const;

private:
    VulkanContext& ctx_;
    VkQueryPool pool_ = VK_NULL_HANDLE;
    uint32_t capacity_ = 0;
    uint32_t used_ = 0;
};

}  // namespace offnet::vk
