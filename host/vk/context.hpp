// VulkanContext: instance (+ validation layers and their messenger), the chosen physical device,
// the logical device and one compute queue. Validation messages are collected and turned into
// an offnet::Error at the next synchronisation point (throw_if_validation_failed).
#pragma once
#include <vulkan/vulkan.h>

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "host/vk/fault_injection.hpp"
#include "offnet/device.hpp"

namespace offnet::vk {

class VulkanContext {
public:
    explicit VulkanContext(const DeviceOptions& options = {});
    ~VulkanContext();
    VulkanContext(const VulkanContext&) = delete;
    VulkanContext& operator=(const VulkanContext&) = delete;

    VkDevice device() const { return device_; }
    VkPhysicalDevice physical_device() const { return physical_; }
    VkQueue queue() const { return queue_; }
    // vkQueueSubmit under the queue's mutex: threads share the one queue (a sequence's sensor
    // pipeline for frame t+1 runs while the network's runs frame t; Vulkan requires queue access
    // to be externally synchronised).
    void submit(const VkSubmitInfo& info, VkFence fence);
    uint32_t queue_family() const { return queue_family_; }
    const VkPhysicalDeviceProperties& properties() const { return props_; }
    const VkPhysicalDeviceMemoryProperties& memory_properties() const { return mem_props_; }
    const DeviceInfo& info() const { return info_; }
    const KernelTuning& tuning() const { return tuning_; }
    bool validation_enabled() const { return validation_; }
    // Fence::wait's bound (DeviceOptions::fence_timeout_s, or OFFNET_FENCE_TIMEOUT_S, or 600 s).
    uint64_t fence_timeout_ns() const { return fence_timeout_ns_; }
    float timestamp_period_ns() const { return props_.limits.timestampPeriod; }
    bool timestamps_supported() const { return timestamps_; }
    // Whether a buffer view of `format` can be read with texelFetch (cached per format).
    bool supports_uniform_texel_format(VkFormat format);

    // Throws an Error listing every validation message received so far (and clears them).
    void throw_if_validation_failed();
    size_t validation_message_count();

    // Enumerates devices without opening one.
    static std::vector<DeviceInfo> enumerate();

    // The test hook for allocation and fence-wait failures, and live-object counts.
    FaultInjection& faults() { return faults_; }

    // The device was lost (VK_ERROR_DEVICE_LOST from a submit or a fence wait). From then on
    // every submit, fence wait and buffer allocation throws DeviceLost instead of touching the
    // device: a lost VkDevice can only be destroyed, so its owner must make a new context.
    bool lost() const { return lost_.load(); }
    // Throws DeviceLost naming `doing` when the device was lost.
    void require_not_lost(const std::string& doing) const;
    // Records the loss (seen while `doing`) and throws DeviceLost.
    [[noreturn]] void device_lost(const std::string& doing);

    // Validation messages that arrived while a context was destroyed (the layers report leaked
    // objects at vkDestroyDevice, when no one can throw them any more), of every context of the
    // process so far; taking them clears them.
    static std::vector<std::string> take_teardown_validation_messages();

private:
    static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                     VkDebugUtilsMessageTypeFlagsEXT types,
                                                     const VkDebugUtilsMessengerCallbackDataEXT* data, void* user);
    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    VkPhysicalDevice physical_ = VK_NULL_HANDLE;
    VkDevice device_ = VK_NULL_HANDLE;
    VkQueue queue_ = VK_NULL_HANDLE;
    uint32_t queue_family_ = 0;
    VkPhysicalDeviceProperties props_{};
    VkPhysicalDeviceMemoryProperties mem_props_{};
    DeviceInfo info_;
    KernelTuning tuning_;
    uint64_t fence_timeout_ns_ = 0;
    bool validation_ = false;
    bool timestamps_ = false;
    std::map<VkFormat, bool> texel_format_support_;
    std::mutex texel_format_mutex_;  // sequences may be recorded on two threads
    std::mutex queue_mutex_;
    std::mutex messages_mutex_;
    std::vector<std::string> messages_;
    FaultInjection faults_;
    std::atomic<bool> lost_{false};
};

}  // namespace offnet::vk
