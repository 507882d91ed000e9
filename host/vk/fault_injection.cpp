#include "host/vk/fault_injection.hpp"

#include "offnet/error.hpp"

namespace offnet::vk {

void FaultInjection::fail_allocation_at(int64_t n) {
    require(n >= 0, "fail_allocation_at: n must be >= 0 (0 disarms)");
    allocation_countdown_.store(n);
}

void FaultInjection::fail_fence_wait_at(int64_t n, VkResult result) {
    require(n >= 0, "fail_fence_wait_at: n must be >= 0 (0 disarms)");
    require(result == VK_ERROR_DEVICE_LOST || result == VK_TIMEOUT,
            "fail_fence_wait_at: a fence wait can only fail with VK_ERROR_DEVICE_LOST or VK_TIMEOUT here");
    // The result first: a thread whose wait takes the fault (seq_cst) then sees it.
    fence_wait_result_.store(result);
    fence_wait_countdown_.store(n);
}

void FaultInjection::disarm() {
    allocation_countdown_.store(0);
    fence_wait_countdown_.store(0);
}

bool FaultInjection::take_armed(std::atomic<int64_t>& countdown, std::atomic<int64_t>& fired, int64_t n) {
    // A CAS loop, not fetch_sub: a disarmed counter must stay 0 when two threads race past the
    // fast path, and exactly one of them may take the fault.
    while (n > 0) {
        if (countdown.compare_exchange_weak(n, n - 1)) {
            if (n != 1) return false;
            fired.fetch_add(1, std::memory_order_relaxed);
            return true;
        }
    }
    return false;
}

}  // namespace offnet::vk
