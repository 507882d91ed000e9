// CommandPool: RAII VkCommandPool on the compute queue family, plus run_one_shot() for blocking
// transfers (staging copies).
#pragma once
#include <vulkan/vulkan.h>

#include <functional>

namespace offnet::vk {

class VulkanContext;

class CommandPool {
public:
    explicit CommandPool(VulkanContext& ctx);
    ~CommandPool();
    CommandPool(const CommandPool&) = delete;
    CommandPool& operator=(const CommandPool&) = delete;
    VkCommandPool handle() const { return pool_; }
    VkCommandBuffer allocate();

private:
    VulkanContext& ctx_;
    VkCommandPool pool_ = VK_NULL_HANDLE;
};

// Records `record` into a fresh command buffer, submits it and waits.
void run_one_shot(VulkanContext& ctx, const std::function<void(VkCommandBuffer)>& record);

}  // namespace offnet::vk
