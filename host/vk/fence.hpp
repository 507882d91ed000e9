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
    // Throws on a timeout (the work may still finish: waiting again is allowed) and DeviceLost
    // when the device was lost (now or before).
    void wait();  // within the context's fence_timeout_ns()
    void reset();
    // The driver's wait alone (no lost-device check, no injected fault, result ignored): before
    // freeing what in-flight work uses, also after a loss (a lost device's wait returns at once).
    // Not bounded: after wait() timed out on a slow device (a software driver at a large size),
    // freeing its memory under work still running would crash the driver, so the destructor
    // that calls this waits for the work (an interrupt ends the process: InterruptScope).
    void settle();

private:
    VulkanContext& ctx_;
    VkFence fence_ = VK_NULL_HANDLE;
};

}  // namespace offnet::vk
