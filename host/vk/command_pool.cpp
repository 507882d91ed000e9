#include "host/vk/command_pool.hpp"

#include "host/vk/context.hpp"
#include "host/vk/fence.hpp"
#include "host/vk/vk_check.hpp"

namespace offnet::vk {

CommandPool::CommandPool(VulkanContext& ctx) : ctx_(ctx) {
    VkCommandPoolCreateInfo ci{VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO};
    ci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    ci.queueFamilyIndex = ctx.queue_family();
    OFFNET_VK(vkCreateCommandPool(ctx.device(), &ci, nullptr, &pool_));
}

CommandPool::~CommandPool() { vkDestroyCommandPool(ctx_.device(), pool_, nullptr); }

VkCommandBuffer CommandPool::allocate() {
    VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
    ai.commandPool = pool_;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    VkCommandBuffer cmd;
    OFFNET_VK(vkAllocateCommandBuffers(ctx_.device(), &ai, &cmd));
    return cmd;
}

void run_one_shot(VulkanContext& ctx, const std::function<void(VkCommandBuffer)>& record) {
    CommandPool pool(ctx);
    VkCommandBuffer cmd = pool.allocate();
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    OFFNET_VK(vkBeginCommandBuffer(cmd, &bi));
    // Make earlier shader writes visible to the copy, and the copy visible to later host reads.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0, nullptr,
                         0, nullptr);
    record(cmd);
    mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT | VK_ACCESS_SHADER_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, 0, 1, &mb, 0, nullptr, 0,
                         nullptr);
    OFFNET_VK(vkEndCommandBuffer(cmd));
    Fence fence(ctx);
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd;
    ctx.submit(si, fence.handle());
    try {
        fence.wait();
    } catch (...) {
        fence.settle();  // the pool and fence go now: the copy must not run on after them
        throw;
    }
    ctx.throw_if_validation_failed();
}

}  // namespace offnet::vk
