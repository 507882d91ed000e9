// Buffer: one VkBuffer with its own VkDeviceMemory. Prefers memory that is both device-local and
// host-visible (lavapipe, integrated GPUs, resizable BAR) so uploads are plain memcpy; otherwise
// device-local memory, filled and read through a staging buffer. An allocation the device cannot
// satisfy is an OutOfDeviceMemory error naming the buffer and its size, with nothing left allocated.
// A buffer owned by a shared_ptr is kept alive by every CommandSequence that records it.
#pragma once
#include <vulkan/vulkan.h>

#include <cstddef>
#include <memory>
#include <string>

namespace offnet::vk {

class VulkanContext;

class Buffer : public std::enable_shared_from_this<Buffer> {
public:
    enum class Memory { Device, HostVisible };
    Buffer(VulkanContext& ctx, VkDeviceSize size_bytes, const std::string& name, Memory memory = Memory::Device);
    ~Buffer();
    Buffer(const Buffer&) = delete;
    Buffer& operator=(const Buffer&) = delete;

    VkBuffer handle() const { return buffer_; }
    VkDeviceSize size() const { return size_; }
    const std::string& name() const { return name_; }
    void* mapped() const { return mapped_; }  // nullptr when not host-visible

    // Blocking copies between host memory and the buffer (staging when not host-visible).
    void upload(const void* src, VkDeviceSize bytes, VkDeviceSize offset = 0);
    void download(void* dst, VkDeviceSize bytes, VkDeviceSize offset = 0) const;

private:
    void allocate_and_bind(Memory memory);
    void release();  // frees whatever exists (also for a constructor that throws)
    VulkanContext& ctx_;
    VkBuffer buffer_ = VK_NULL_HANDLE;
    VkDeviceMemory memory_ = VK_NULL_HANDLE;
    VkDeviceSize size_ = 0;
    void* mapped_ = nullptr;
    std::string name_;
};

// Index of a memory type allowed by `type_bits` that has all `wanted` flags, or -1.
int find_memory_type(const VkPhysicalDeviceMemoryProperties& props, uint32_t type_bits, VkMemoryPropertyFlags wanted);

}  // namespace offnet::vk
