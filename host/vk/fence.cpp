#include "host/vk/fence.hpp"

#include <cstdint>
#include <string>

#include "host/vk/context.hpp"
#include "host/vk/vk_check.hpp"

namespace offnet::vk {

Fence::Fence(VulkanContext& ctx) : ctx_(ctx) {
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    OFFNET_VK(vkCreateFence(ctx.device(), &fci, nullptr, &fence_));
}

Fence::~Fence() { vkDestroyFence(ctx_.device(), fence_, nullptr); }

void Fence::wait() {
    const uint64_t timeout_ns = ctx_.fence_timeout_ns();
    ctx_.require_not_lost("waiting for GPU work");
    const VkResult injected = ctx_.faults().take_fence_wait_fault();
    VkResult r = vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, timeout_ns);
    if (r == VK_SUCCESS) r = injected;
    if (r == VK_TIMEOUT)
        throw Error("GPU work did not finish within the fence timeout of " + std::to_string(timeout_ns / 1000000) +
                    " ms (device hung, or slower than that: OFFNET_FENCE_TIMEOUT_S or "
                    "DeviceOptions::fence_timeout_s give it longer)");
    if (r == VK_ERROR_DEVICE_LOST) ctx_.device_lost("waiting for GPU work");
    check(r, "vkWaitForFences");
}

void Fence::settle() { vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, UINT64_MAX); }

void Fence::reset() { OFFNET_VK(vkResetFences(ctx_.device(), 1, &fence_)); }

}  // namespace offnet::vk
