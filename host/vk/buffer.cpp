#include "host/vk/buffer.hpp"

#include <cstdio>
#include <cstring>

#include "host/vk/command_pool.hpp"
#include "host/vk/context.hpp"
#include "host/vk/vk_check.hpp"

namespace offnet::vk {

int find_memory_type(const VkPhysicalDeviceMemoryProperties& props, uint32_t type_bits, VkMemoryPropertyFlags wanted) {
    for (uint32_t i = 0; i < props.memoryTypeCount; ++i)
        if ((type_bits & (1u << i)) && (props.memoryTypes[i].propertyFlags & wanted) == wanted)
            return static_cast<int>(i);
    return -1;
}

namespace {
std::string mib(VkDeviceSize bytes) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
    return text;
}
}  // namespace

Buffer::Buffer(VulkanContext& ctx, VkDeviceSize size_bytes, const std::string& name, Memory memory)
    : ctx_(ctx), size_(size_bytes == 0 ? 4 : size_bytes), name_(name) {
    if (ctx.lost()) ctx.require_not_lost("allocating buffer '" + name + "'");
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = size_;
    bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                VK_BUFFER_USAGE_TRANSFER_DST_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT;
    bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    const VkResult created = vkCreateBuffer(ctx.device(), &bci, nullptr, &buffer_);
    // lavapipe (and others) refuse a buffer too large for the device already here.
    if (created == VK_ERROR_OUT_OF_DEVICE_MEMORY || created == VK_ERROR_OUT_OF_HOST_MEMORY) {
        buffer_ = VK_NULL_HANDLE;
        throw OutOfDeviceMemory("buffer '" + name + "' of " + std::to_string(size_) + " bytes (" + mib(size_) +
                                "): out of " + (created == VK_ERROR_OUT_OF_HOST_MEMORY ? "host" : "device") +
                                " memory (vkCreateBuffer returned " + result_name(created) + ")");
    }
    OFFNET_VK(created);
    ctx.faults().buffer_created();
    // The destructor does not run for a constructor that throws: free what exists so far.
    try {
        allocate_and_bind(memory);
    } catch (...) {
        release();
        throw;
    }
}

void Buffer::allocate_and_bind(Memory memory) {
    VkMemoryRequirements req;
    vkGetBufferMemoryRequirements(ctx_.device(), buffer_, &req);
    const auto& mp = ctx_.memory_properties();
    const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
    int type = -1;
    if (memory == Memory::Device) {
        type = find_memory_type(mp, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | host);
        if (type < 0) type = find_memory_type(mp, req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    }
    if (type < 0) type = find_memory_type(mp, req.memoryTypeBits, host);
    if (type < 0) throw Error("buffer '" + name_ + "': no suitable memory type");
    VkMemoryAllocateInfo mai{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
    mai.allocationSize = req.size;
    mai.memoryTypeIndex = static_cast<uint32_t>(type);
    const VkResult r = ctx_.faults().take_allocation_fault() ? VK_ERROR_OUT_OF_DEVICE_MEMORY
                                                             : vkAllocateMemory(ctx_.device(), &mai, nullptr, &memory_);
    if (r != VK_SUCCESS) memory_ = VK_NULL_HANDLE;  // nothing for release() to free
    if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY)
        throw OutOfDeviceMemory("buffer '" + name_ + "' of " + std::to_string(req.size) + " bytes (" + mib(req.size) +
                                "): out of " + (r == VK_ERROR_OUT_OF_HOST_MEMORY ? "host" : "device") +
                                " memory (vkAllocateMemory returned " + result_name(r) + ")");
    if (r == VK_ERROR_DEVICE_LOST) ctx_.device_lost("allocating buffer '" + name_ + "'");
    if (r != VK_SUCCESS)
        throw Error("buffer '" + name_ + "': vkAllocateMemory of " + std::to_string(req.size) +
                    " bytes failed: " + result_name(r));
    ctx_.faults().memory_allocated();
    OFFNET_VK(vkBindBufferMemory(ctx_.device(), buffer_, memory_, 0));
    if ((mp.memoryTypes[type].propertyFlags & host) == host)
        OFFNET_VK(vkMapMemory(ctx_.device(), memory_, 0, VK_WHOLE_SIZE, 0, &mapped_));
}

Buffer::~Buffer() { release(); }

void Buffer::release() {
    if (mapped_) vkUnmapMemory(ctx_.device(), memory_);
    if (buffer_) {
        vkDestroyBuffer(ctx_.device(), buffer_, nullptr);
        ctx_.faults().buffer_destroyed();
    }
    if (memory_) {
        vkFreeMemory(ctx_.device(), memory_, nullptr);
        ctx_.faults().memory_freed();
    }
    mapped_ = nullptr;
    buffer_ = VK_NULL_HANDLE;
    memory_ = VK_NULL_HANDLE;
}

void Buffer::upload(const void* src, VkDeviceSize bytes, VkDeviceSize offset) {
    require(offset + bytes <= size_, "upload of " + std::to_string(bytes) + " bytes at offset " +
                                         std::to_string(offset) + " overflows buffer '" + name_ + "' of " +
                                         std::to_string(size_) + " bytes");
    if (bytes == 0) return;
    if (mapped_) {
        std::memcpy(static_cast<char*>(mapped_) + offset, src, bytes);
        return;
    }
    Buffer staging(ctx_, bytes, name_ + ".staging", Memory::HostVisible);
    std::memcpy(staging.mapped(), src, bytes);
    run_one_shot(ctx_, [&](VkCommandBuffer cmd) {
        VkBufferCopy region{0, offset, bytes};
        vkCmdCopyBuffer(cmd, staging.handle(), buffer_, 1, &region);
    });
}

void Buffer::download(void* dst, VkDeviceSize bytes, VkDeviceSize offset) const {
    require(offset + bytes <= size_,
            "download of " + std::to_string(bytes) + " bytes overflows buffer '" + name_ + "'");
    if (bytes == 0) return;
    if (mapped_) {
        std::memcpy(dst, static_cast<const char*>(mapped_) + offset, bytes);
        return;
    }
    Buffer staging(ctx_, bytes, name_ + ".staging", Memory::HostVisible);
    run_one_shot(ctx_, [&](VkCommandBuffer cmd) {
        VkBufferCopy region{offset, 0, bytes};
        vkCmdCopyBuffer(cmd, buffer_, staging.handle(), 1, &region);
    });
    std::memcpy(dst, staging.mapped(), bytes);
}

}  // namespace offnet::vk
