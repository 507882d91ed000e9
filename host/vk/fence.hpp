// Fence: RAII VkFence with a bounded wait (a hung device becomes an Error, not a hang).
#pragma once
#include <vulkan/vulkan.h>

#include <cstdint>

namespace offnet::vk {

class VulkanContext;

class Fence {
public:
    explicit Fence(VulkanContext& ctx);
    ~Fence();
    Fence(const Fence&) = delete;
    Fence& operator=(const Fence&) = delete;
    VkFence handle() const { return fence_; }
    void wait(uint64_t timeout_ns = 600ull * 1000 * 1000 * 1000);  // 10 minutes
    void reset();

private:
    VulkanContext& ctx_;
    VkFence fence_ = VK_NULL_HANDLE;
};

}  // namespace offnet::vk
