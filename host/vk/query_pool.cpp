#include "host/vk/query_pool.hpp"

#include "host/vk/context.hpp"
#include "host/vk/vk_check.hpp"

namespace offnet::vk {

TimestampQueryPool::TimestampQueryPool(VulkanContext& ctx, uint32_t capacity) : ctx_(ctx), capacity_(capacity) {
    if (!ctx.timestamps_supported() || capacity == 0) {
        capacity_ = 0;
        return;
    }
    VkQueryPoolCreateInfo ci{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    ci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    ci.queryCount = capacity;
    OFFNET_VK(vkCreateQueryPool(ctx.device(), &ci, nullptr, &pool_));
}

TimestampQueryPool::~TimestampQueryPool() {
    if (pool_) vkDestroyQueryPool(ctx_.device(), pool_, nullptr);
}

void TimestampQueryPool::reset(VkCommandBuffer cmd) {
    used_ = 0;
    if (pool_) vkCmdResetQueryPool(cmd, pool_, 0, capacity_);
}

int TimestampQueryPool::write(VkCommandBuffer cmd) {
    if (!pool_ || used_ >= capacity_) return -1;
    vkCmdWriteTimestamp(cmd, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_, used_);
    return static_cast<int>(used_++);
}

std::vector<double> TimestampQueryPool::read_ms() const {
    std::vector<double> out;
    if (!pool_ || used_ == 0) return out;
    std::vector<uint64_t> ticks(used_);
    OFFNET_VK(vkGetQueryPoolResults(ctx_.device(), pool_, 0, used_, used_ * sizeof(uint64_t), ticks.data(),
                                    sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
    double period = ctx_.timestamp_period_ns();
    for (auto t : ticks) out.push_back(static_cast<double>(t - ticks[0]) * period * 1e-6);
    return out;
}

}  // namespace offnet::vk
