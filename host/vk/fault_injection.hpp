// FaultInjection: a test hook that makes the Vulkan runtime see the failures a real device can
// give, so their error paths can be tested: the n-th memory allocation from now fails with
// VK_ERROR_OUT_OF_DEVICE_MEMORY (without calling the driver), the n-th fence wait from now
// returns VK_ERROR_DEVICE_LOST (or VK_TIMEOUT). One per VulkanContext (ctx.faults()), so a test
// arms only its own engine. Off by default; when off, each allocation or wait costs one relaxed
// atomic load. Thread-safe: the counters are atomics, and exactly one call takes each fault.
// It also counts the context's live VkDeviceMemory and VkBuffer objects, so tests can assert
// that an error path freed everything.
#pragma once
#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>

namespace offnet::vk {

class FaultInjection {
public:
    // The n-th vkAllocateMemory from now (n >= 1) returns VK_ERROR_OUT_OF_DEVICE_MEMORY; n = 0
    // disarms. A fault fires once.
    void fail_allocation_at(int64_t n);
    // The n-th fence wait from now (n >= 1) returns `result` (VK_ERROR_DEVICE_LOST or VK_TIMEOUT);
    // n = 0 disarms. The driver's wait still runs first: a lost device's work is abandoned before
    // its objects may be freed, so the simulated loss must not leave real work in flight.
    void fail_fence_wait_at(int64_t n, VkResult result = VK_ERROR_DEVICE_LOST);
    void disarm();

    // Called by the runtime (buffer.cpp, fence.cpp): whether this allocation / wait fails.
    bool take_allocation_fault() { return take(allocation_countdown_, allocation_faults_fired_); }
    // VK_SUCCESS, or the result the armed fence wait returns.
    VkResult take_fence_wait_fault() {
        if (!take(fence_wait_countdown_, fence_wait_faults_fired_)) return VK_SUCCESS;
        return fence_wait_result_.load();
    }

    // How many injected faults fired (tests: the armed fault was reached).
    int64_t allocation_faults_fired() const { return allocation_faults_fired_.load(); }
    int64_t fence_wait_faults_fired() const { return fence_wait_faults_fired_.load(); }

    // Live-object accounting (every build type; one atomic add per object).
    void memory_allocated() { live_memory_.fetch_add(1, std::memory_order_relaxed); }
    void memory_freed() { live_memory_.fetch_sub(1, std::memory_order_relaxed); }
    void buffer_created() { live_buffers_.fetch_add(1, std::memory_order_relaxed); }
    void buffer_destroyed() { live_buffers_.fetch_sub(1, std::memory_order_relaxed); }
    int64_t live_memory_allocations() const { return live_memory_.load(); }
    int64_t live_buffers() const { return live_buffers_.load(); }

private:
    // Counts down an armed counter; true (and `fired` counted) for the one call that takes it
    // from 1 to 0. The fast path, disarmed, is the one load.
    static bool take(std::atomic<int64_t>& countdown, std::atomic<int64_t>& fired) {
        int64_t n = countdown.load(std::memory_order_relaxed);
        if (n == 0) return false;
        return take_armed(countdown, fired, n);
    }
    static bool take_armed(std::atomic<int64_t>& countdown, std::atomic<int64_t>& fired, int64_t n);

    std::atomic<int64_t> allocation_countdown_{0};
    std::atomic<int64_t> fence_wait_countdown_{0};
    std::atomic<VkResult> fence_wait_result_{VK_ERROR_DEVICE_LOST};
    std::atomic<int64_t> allocation_faults_fired_{0};
    std::atomic<int64_t> fence_wait_faults_fired_{0};
    std::atomic<int64_t> live_memory_{0};
    std::atomic<int64_t> live_buffers_{0};
};

}  // namespace offnet::vk
