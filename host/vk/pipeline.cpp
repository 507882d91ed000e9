#include "host/vk/pipeline.hpp"

#include "host/shader_registry.hpp"
#include "host/vk/context.hpp"
#include "host/vk/vk_check.hpp"
#include "offnet/error.hpp"

namespace offnet::vk {
namespace {
// common.glsl's OFFNET_HALF_INPUTS.
constexpr uint32_t kHalfInputsConstantId = 30;

// A pipeline whose bindings exceed the device's per-stage descriptor limits is refused by name
// (Vulkan guarantees only 4 storage buffers and 4 texel buffers a stage).
void require_descriptor_limits(const VulkanContext& ctx, const PipelineDesc& desc) {
    const auto& lim = ctx.properties().limits;
    uint32_t storage = 0, texel = 0;
    for (VkDescriptorType t : desc.bindings) (t == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER ? storage : texel) += 1;
    const std::string where = "shader '" + desc.shader + "' on device '" + ctx.info().name + "': ";
    require(storage <= lim.maxPerStageDescriptorStorageBuffers,
            where + std::to_string(storage) + " storage buffers, more than its maxPerStageDescriptorStorageBuffers (" +
                std::to_string(lim.maxPerStageDescriptorStorageBuffers) + ")");
    require(texel <= lim.maxPerStageDescriptorSampledImages,
            where + std::to_string(texel) + " texel buffers, more than its maxPerStageDescriptorSampledImages (" +
                std::to_string(lim.maxPerStageDescriptorSampledImages) + ")");
    require(desc.push_constant_bytes <= lim.maxPushConstantsSize,
            where + std::to_string(desc.push_constant_bytes) + " bytes of push constants, more than its " +
                "maxPushConstantsSize (" + std::to_string(lim.maxPushConstantsSize) + ")");
}
}  // namespace

std::string PipelineDesc::key() const {
    std::string k = shader + "|b";
    for (auto b : bindings) k += std::to_string(static_cast<int>(b)) + ",";
    k += "|p" + std::to_string(push_constant_bytes) + "|s";
    for (auto s : spec_constants) k += std::to_string(s) + ",";
    if (storage_inputs) k += "|h" + std::to_string(half_inputs);
    return k;
}

ComputePipeline::ComputePipeline(VulkanContext& ctx, const PipelineDesc& desc) : ctx_(ctx), desc_(desc) {
    const ShaderBlob* blob = find_shader(desc.shader);
    if (!blob) throw Error("no embedded shader named '" + desc.shader + "'");
    require_descriptor_limits(ctx, desc);
    VkDevice dev = ctx.device();
    try {
        VkShaderModuleCreateInfo smci{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
        smci.codeSize = blob->size_bytes;
        smci.pCode = blob->code;
        OFFNET_VK(vkCreateShaderModule(dev, &smci, nullptr, &module_));

        std::vector<VkDescriptorSetLayoutBinding> lb(desc.bindings.size());
        for (size_t i = 0; i < lb.size(); ++i) {
            lb[i].binding = static_cast<uint32_t>(i);
            lb[i].descriptorType = desc.bindings[i];
            lb[i].descriptorCount = 1;
            lb[i].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
        }
        VkDescriptorSetLayoutCreateInfo dslci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
        dslci.bindingCount = static_cast<uint32_t>(lb.size());
        dslci.pBindings = lb.data();
        OFFNET_VK(vkCreateDescriptorSetLayout(dev, &dslci, nullptr, &set_layout_));

        VkPushConstantRange pcr{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_constant_bytes};
        VkPipelineLayoutCreateInfo plci{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
        plci.setLayoutCount = 1;
        plci.pSetLayouts = &set_layout_;
        plci.pushConstantRangeCount = desc.push_constant_bytes ? 1 : 0;
        plci.pPushConstantRanges = &pcr;
        OFFNET_VK(vkCreatePipelineLayout(dev, &plci, nullptr, &layout_));

        std::vector<uint32_t> values = desc.spec_constants;
        std::vector<VkSpecializationMapEntry> entries(values.size());
        for (size_t i = 0; i < entries.size(); ++i)
            entries[i] = {static_cast<uint32_t>(i), static_cast<uint32_t>(i * 4), 4};
        if (desc.storage_inputs) {
            entries.push_back({kHalfInputsConstantId, static_cast<uint32_t>(values.size() * 4), 4});
            values.push_back(desc.half_inputs);
        }
        VkSpecializationInfo si{static_cast<uint32_t>(entries.size()), entries.data(), values.size() * 4,
                                values.data()};
        VkComputePipelineCreateInfo cpci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
        cpci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
        cpci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
        cpci.stage.module = module_;
        cpci.stage.pName = "main";
        cpci.stage.pSpecializationInfo = entries.empty() ? nullptr : &si;
        cpci.layout = layout_;
        OFFNET_VK(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &cpci, nullptr, &pipeline_));
        ctx.throw_if_validation_failed();
    } catch (const Error& e) {
        release();
        throw Error("pipeline for shader '" + desc.shader + "': " + e.what());
    }
}

ComputePipeline::~ComputePipeline() { release(); }

void ComputePipeline::release() {
    VkDevice dev = ctx_.device();
    if (pipeline_) vkDestroyPipeline(dev, pipeline_, nullptr);
    if (layout_) vkDestroyPipelineLayout(dev, layout_, nullptr);
    if (set_layout_) vkDestroyDescriptorSetLayout(dev, set_layout_, nullptr);
    if (module_) vkDestroyShaderModule(dev, module_, nullptr);
    pipeline_ = VK_NULL_HANDLE;
    layout_ = VK_NULL_HANDLE;
    set_layout_ = VK_NULL_HANDLE;
    module_ = VK_NULL_HANDLE;
}

size_t PipelineCache::size() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return pipelines_.size();
}

ComputePipeline& PipelineCache::get(const PipelineDesc& desc) {
    std::string k = desc.key();
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = pipelines_.find(k);
    if (it != pipelines_.end()) return *it->second;
    auto p = std::make_unique<ComputePipeline>(ctx_, desc);
    auto& ref = *p;
    pipelines_.emplace(k, std::move(p));
    return ref;
}

}  // namespace offnet::vk
