#include "host/vk/fence.hpp"

#include "host/vk/context.hpp"
#include "host/vk/vk_check.hpp"

namespace offnet::vk {

Fence::Fence(VulkanContext& ctx) : ctx_(ctx) {
    VkFenceCreateInfo fci{VK_STRUCTURE_TYPE_FENCE_CREATE_INFO};
    OFFNET_VK(vkCreateFence(ctx.device(), &fci, nullptr, &fence_));
}

Fence::~Fence() { vkDestroyFence(ctx_.device(), fence_, nullptr); }

void Fence::wait(uint64_t timeout_ns) {
    VkResult r = vkWaitForFences(ctx_.device(), 1, &fence_, VK_TRUE, timeout_ns);
    if (r == VK_TIMEOUT) throw Error("GPU work did not finish within the fence timeout (device hung?)");
    check(r, "vkWaitForFences");
}

void Fence::reset() { OFFNET_VK(vkResetFences(ctx_.device(), 1, &fence_)); }

}  // namespace offnet::vk
