// ComputePipeline: shader module + descriptor set layout + pipeline layout + pipeline for one
// embedded shader variant with its specialization constants (constant_id i = spec[i], 32-bit).
// PipelineCache: builds each (variant, bindings, push size, spec constants) once.
#pragma once
#include <vulkan/vulkan.h>

#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace offnet::vk {

class VulkanContext;

struct PipelineDesc {
    std::string shader;                      // variant name in the shader registry
    std::vector<VkDescriptorType> bindings;  // binding i of set 0
    uint32_t push_constant_bytes = 0;
    std::vector<uint32_t> spec_constants;  // constant_id 0..n-1
    // The `_ssbo` form (common.glsl, STORAGE_INPUTS): bit b of constant_id 30 says binding b holds
    // fp16 texels. Set by CommandSequence::dispatch when it chooses that form.
    bool storage_inputs = false;
    uint32_t half_inputs = 0;
    // The shader writes packed binary16 to its storage-buffer outputs (an fp16 variant, chosen by
    // output_pipeline() in host/gpu_tensor.hpp): CommandSequence::dispatch then requires every
    // buffer it writes to be fp16-stored, and refuses an fp16 buffer to a shader without it.
    bool writes_half = false;
    std::string key() const;
};

class ComputePipeline {
public:
    ComputePipeline(VulkanContext& ctx, const PipelineDesc& desc);
    ~ComputePipeline();
    ComputePipeline(const ComputePipeline&) = delete;
    ComputePipeline& operator=(const ComputePipeline&) = delete;

    VkPipeline handle() const { return pipeline_; }
    VkPipelineLayout layout() const { return layout_; }
    VkDescriptorSetLayout set_layout() const { return set_layout_; }
    const PipelineDesc& desc() const { return desc_; }

private:
    void release();
    VulkanContext& ctx_;
    PipelineDesc desc_;
    VkShaderModule module_ = VK_NULL_HANDLE;
    VkDescriptorSetLayout set_layout_ = VK_NULL_HANDLE;
    VkPipelineLayout layout_ = VK_NULL_HANDLE;
    VkPipeline pipeline_ = VK_NULL_HANDLE;
};

class PipelineCache {
public:
    explicit PipelineCache(VulkanContext& ctx) : ctx_(ctx) {}
    // Thread-safe (sequences may be recorded on two threads); returned pipelines live as long
    // as the cache.
    ComputePipeline& get(const PipelineDesc& desc);
    size_t size() const;

private:
    VulkanContext& ctx_;
    mutable std::mutex mutex_;
    std::map<std::string, std::unique_ptr<ComputePipeline>> pipelines_;
};

}  // namespace offnet::vk
