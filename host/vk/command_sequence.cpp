#include "host/vk/command_sequence.hpp"

#include "host/vk/buffer.hpp"
#include "host/vk/context.hpp"
#include "host/vk/vk_check.hpp"
#include "offnet/error.hpp"

namespace offnet::vk {
namespace {
constexpr uint32_t kSetsPerPool = 256;
constexpr uint32_t kDescriptorsPerPool = 256 * 8;

// Bytes of one texel of a texel-buffer view format (the formats BufferRef allows).
VkDeviceSize texel_bytes(VkFormat format) {
    switch (format) {
        case VK_FORMAT_R32G32B32A32_SFLOAT:
        case VK_FORMAT_R32G32B32A32_UINT: return 16;
        case VK_FORMAT_R16G16B16A16_SFLOAT: return 8;
        case VK_FORMAT_R32_UINT: return 4;  // FuseNet's packed pooling offsets
        default: throw Error("texel binding: unsupported view format " + std::to_string(int(format)));
    }
}
}  // namespace

CommandSequence::CommandSequence(VulkanContext& ctx, PipelineCache& pipelines, uint32_t max_timestamps)
    : ctx_(ctx), pipelines_(pipelines), pool_(ctx), fence_(ctx), timestamps_(ctx, max_timestamps),
      tuning_(ctx.tuning()) {
    cmd_ = pool_.allocate();
}

CommandSequence::~CommandSequence() {
    // Its command buffer, descriptor sets, views and held buffers must outlive the work; a
    // destructor must not throw, so the raw wait (also after a timeout or a loss).
    if (in_flight_) fence_.settle();
    reset_descriptor_pools();
}

void CommandSequence::hold(const Buffer& buffer) {
    if (held_.count(&buffer)) return;
    if (std::shared_ptr<const Buffer> owner = buffer.weak_from_this().lock()) held_.emplace(&buffer, std::move(owner));
}

VkBufferView CommandSequence::texel_view(const Buffer& buffer, VkDeviceSize offset, VkDeviceSize range,
                                         VkFormat format) {
    const auto& lim = ctx_.properties().limits;
    const VkDeviceSize texel = texel_bytes(format);
    require(ctx_.supports_uniform_texel_format(format), "texel binding of '" + buffer.name() +
                                                            "': the device cannot read view format " +
                                                            std::to_string(int(format)) + " as a uniform texel buffer");
    require(range % texel == 0, "texel binding of '" + buffer.name() + "': " + std::to_string(range) +
                                    " bytes is not a whole number of " + std::to_string(texel) + "-byte texels");
    require(range / texel <= lim.maxTexelBufferElements, "texel binding of '" + buffer.name() + "' has " +
                                                             std::to_string(range / texel) +
                                                             " texels, more than the device's maxTexelBufferElements");
    require(offset % lim.minTexelBufferOffsetAlignment == 0,
            "texel binding of '" + buffer.name() + "': offset not aligned to minTexelBufferOffsetAlignment");
    VkBufferViewCreateInfo ci{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
    ci.buffer = buffer.handle();
    ci.format = format;
    ci.offset = offset;
    ci.range = range;
    VkBufferView view;
    OFFNET_VK(vkCreateBufferView(ctx_.device(), &ci, nullptr, &view));
    texel_views_.push_back(view);
    return view;
}

void CommandSequence::reset_descriptor_pools() {
    for (auto p : descriptor_pools_) vkDestroyDescriptorPool(ctx_.device(), p, nullptr);
    descriptor_pools_.clear();
    for (auto v : texel_views_) vkDestroyBufferView(ctx_.device(), v, nullptr);
    texel_views_.clear();
    sets_in_last_pool_ = kSetsPerPool;
}

VkDescriptorSet CommandSequence::allocate_set(VkDescriptorSetLayout layout) {
    if (descriptor_pools_.empty() || sets_in_last_pool_ >= kSetsPerPool) {
        VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kDescriptorsPerPool},
                                        {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kDescriptorsPerPool}};
        VkDescriptorPoolCreateInfo ci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
        ci.maxSets = kSetsPerPool;
        ci.poolSizeCount = 2;
        ci.pPoolSizes = sizes;
        VkDescriptorPool pool;
        OFFNET_VK(vkCreateDescriptorPool(ctx_.device(), &ci, nullptr, &pool));
        descriptor_pools_.push_back(pool);
        sets_in_last_pool_ = 0;
    }
    VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
    ai.descriptorPool = descriptor_pools_.back();
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout;
    VkDescriptorSet set;
    OFFNET_VK(vkAllocateDescriptorSets(ctx_.device(), &ai, &set));
    ++sets_in_last_pool_;
    return set;
}

std::string CommandSequence::dispatched_variants_str() const {
    std::string s;
    for (const std::string& v : dispatched_) s += (s.empty() ? "" : ", ") + v;
    return s.empty() ? "(none)" : s;
}

void CommandSequence::begin() {
    require(!recording_, "CommandSequence::begin called twice without end");
    if (in_flight_) wait();
    OFFNET_VK(vkResetCommandBuffer(cmd_, 0));
    reset_descriptor_pools();
    held_.clear();
    states_.clear();
    labels_.clear();
    stage_variants_.clear();
    stage_dispatched_.clear();
    dispatched_.clear();
    dispatches_ = 0;
    barriers_ = 0;
    VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
    OFFNET_VK(vkBeginCommandBuffer(cmd_, &bi));
    // Host writes (uploads into mapped memory) before this submission become visible to shaders.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_HOST_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT;
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_HOST_BIT,
                         VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0, nullptr,
                         0, nullptr);
    timestamps_.reset(cmd_);
    timestamps_.write(cmd_);
    recording_ = true;
}

bool CommandSequence::texel_views_fit(const PipelineDesc& desc, const std::vector<BufferRef>& buffers) {
    const auto& lim = ctx_.properties().limits;
    for (size_t i = 0; i < buffers.size() && i < desc.bindings.size(); ++i) {
        if (desc.bindings[i] != VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER || !buffers[i].buffer) continue;
        const BufferRef& b = buffers[i];
        const VkDeviceSize range = b.range == VK_WHOLE_SIZE ? b.buffer->size() - b.offset : b.range;
        if (range / texel_bytes(b.texel_format) > lim.maxTexelBufferElements) return false;
        if (b.offset % lim.minTexelBufferOffsetAlignment != 0) return false;
        if (!ctx_.supports_uniform_texel_format(b.texel_format)) return false;
    }
    return true;
}

PipelineDesc CommandSequence::input_form(const PipelineDesc& desc, const std::vector<BufferRef>& buffers) {
    bool texel_inputs = false;
    for (VkDescriptorType t : desc.bindings) texel_inputs |= t == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    const std::string& mode = tuning_.input_binding;
    require(mode.empty() || mode == "texel" || mode == "storage",
            "kernel tuning: input binding '" + mode + "' is unknown (expected texel or storage)");
    if (!texel_inputs || mode == "texel" || (mode.empty() && texel_views_fit(desc, buffers))) return desc;
    PipelineDesc storage = desc;
    storage.shader += "_ssbo";
    storage.storage_inputs = true;
    for (size_t i = 0; i < storage.bindings.size(); ++i) {
        if (storage.bindings[i] != VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER) continue;
        storage.bindings[i] = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        if (i < buffers.size() && buffers[i].texel_format == VK_FORMAT_R16G16B16A16_SFLOAT)
            storage.half_inputs |= 1u << i;
    }
    return storage;
}

void CommandSequence::dispatch(const PipelineDesc& requested, const std::vector<BufferRef>& buffers, const void* push,
                               uint32_t gx, uint32_t gy, uint32_t gz) {
    require(recording_, "dispatch of '" + requested.shader + "' outside begin()/end()");
    const bool f16_shader = requested.writes_half;  // kept by the "_ssbo" input form too
    const PipelineDesc desc = input_form(requested, buffers);
    dispatched_.insert(desc.shader);
    stage_dispatched_.insert(desc.shader);
    const auto& lim = ctx_.properties().limits;
    require(gx >= 1 && gy >= 1 && gz >= 1, "dispatch of '" + desc.shader + "' with an empty grid");
    require(gx <= lim.maxComputeWorkGroupCount[0] && gy <= lim.maxComputeWorkGroupCount[1] &&
                gz <= lim.maxComputeWorkGroupCount[2],
            "dispatch of '" + desc.shader + "': grid " + std::to_string(gx) + "x" + std::to_string(gy) + "x" +
                std::to_string(gz) + " exceeds the device's maxComputeWorkGroupCount");
    require(buffers.size() == desc.bindings.size(), "dispatch of '" + desc.shader +
                                                        "': " + std::to_string(buffers.size()) + " buffers for " +
                                                        std::to_string(desc.bindings.size()) + " bindings");
    ComputePipeline& pipe = pipelines_.get(desc);
    for (const BufferRef& b : buffers)
        if (b.buffer) hold(*b.buffer);

    // Barrier from the last accesses (read-after-write, write-after-read, write-after-write).
    bool need_barrier = false;
    for (const auto& b : buffers) {
        require(b.buffer != nullptr, "dispatch of '" + desc.shader + "': null buffer");
        auto it = states_.find(b.buffer->handle());
        if (it == states_.end()) continue;
        bool writes = b.access != Access::Read;
        if (it->second.written || (writes && it->second.read)) need_barrier = true;
    }
    if (need_barrier) {
        VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
        mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
        mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT;
        vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                             VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
        states_.clear();
        ++barriers_;
    }
    for (const auto& b : buffers) {
        auto& st = states_[b.buffer->handle()];
        if (b.access != Access::Write) st.read = true;
        if (b.access != Access::Read) st.written = true;
    }

    VkDescriptorSet set = allocate_set(pipe.set_layout());
    std::vector<VkDescriptorBufferInfo> infos(buffers.size());
    std::vector<VkBufferView> views(buffers.size(), VK_NULL_HANDLE);
    std::vector<VkWriteDescriptorSet> writes(buffers.size());
    for (size_t i = 0; i < buffers.size(); ++i) {
        const auto& b = buffers[i];
        const bool texel = desc.bindings[i] == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
        const bool input = requested.bindings[i] == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;  // read as texels
        // fp16 storage first (a float32 shader would also size its range in floats): only the
        // writes_half variants write packed halves, and they write nothing else.
        if (!input) {
            require(!b.half_storage || (f16_shader && b.access == Access::Write),
                    "dispatch of '" + desc.shader + "': binding " + std::to_string(i) + " ('" + b.buffer->name() +
                        "') is stored as fp16, but the shader " +
                        (f16_shader ? "reads it as a storage buffer" : "reads or writes it as float32"));
            require(!f16_shader || b.access == Access::Read || b.half_storage,
                    "dispatch of '" + desc.shader + "': binding " + std::to_string(i) + " ('" + b.buffer->name() +
                        "') is float32, but the shader writes packed fp16");
        }
        VkDeviceSize range = b.range == VK_WHOLE_SIZE ? b.buffer->size() - b.offset : b.range;
        require(b.offset + range <= b.buffer->size(), "dispatch of '" + desc.shader + "': binding " +
                                                          std::to_string(i) + " ('" + b.buffer->name() +
                                                          "') range exceeds the buffer");
        require(texel || range <= lim.maxStorageBufferRange,
                "dispatch of '" + desc.shader + "': binding " + std::to_string(i) + " ('" + b.buffer->name() +
                    "') is " + std::to_string(range) + " bytes, more than device '" + ctx_.info().name +
                    "' allows one binding (maxStorageBufferRange " + std::to_string(lim.maxStorageBufferRange) +
                    "); a smaller input size fits");
        require(b.offset % lim.minStorageBufferOffsetAlignment == 0,
                "dispatch of '" + desc.shader + "': binding offset " + std::to_string(b.offset) +
                    " is not a multiple of minStorageBufferOffsetAlignment");
        require(!input || texel || range % 4 == 0, "dispatch of '" + desc.shader + "': binding " + std::to_string(i) +
                                                       " is not a whole number of 32-bit words");
        infos[i] = {b.buffer->handle(), b.offset, range};
        if (texel) {
            require(b.access == Access::Read,
                    "texel binding " + std::to_string(i) + " of '" + desc.shader + "' must be read-only");
            views[i] = texel_view(*b.buffer, b.offset, range, b.texel_format);
        }
        writes[i] = VkWriteDescriptorSet{VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
        writes[i].dstSet = set;
        writes[i].dstBinding = static_cast<uint32_t>(i);
        writes[i].descriptorCount = 1;
        writes[i].descriptorType = desc.bindings[i];
        if (texel)
            writes[i].pTexelBufferView = &views[i];
        else
            writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(ctx_.device(), static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);
    vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipe.handle());
    vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, pipe.layout(), 0, 1, &set, 0, nullptr);
    if (desc.push_constant_bytes)
        vkCmdPushConstants(cmd_, pipe.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_constant_bytes, push);
    vkCmdDispatch(cmd_, gx, gy, gz);
    ++dispatches_;
}

void CommandSequence::copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes, VkDeviceSize src_offset,
                           VkDeviceSize dst_offset) {
    require(recording_, "copy outside begin()/end()");
    require(src_offset + bytes <= src.size() && dst_offset + bytes <= dst.size(),
            "copy of " + std::to_string(bytes) + " bytes from '" + src.name() + "' to '" + dst.name() +
                "' exceeds a buffer");
    // Copies always get a full barrier before and after: they are rare (uploads, staging).
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
    VkBufferCopy region{src_offset, dst_offset, bytes};
    vkCmdCopyBuffer(cmd_, src.handle(), dst.handle(), 1, &region);
    hold(src);
    hold(dst);
    states_.clear();
    states_[dst.handle()].written = true;
    ++barriers_;
}

void CommandSequence::fill_zero(const Buffer& dst) {
    require(recording_, "fill outside begin()/end()");
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
    vkCmdFillBuffer(cmd_, dst.handle(), 0, VK_WHOLE_SIZE, 0);
    hold(dst);
    states_.clear();
    states_[dst.handle()].written = true;
    ++barriers_;
}

void CommandSequence::mark(const std::string& label) {
    require(recording_, "mark outside begin()/end()");
    if (timestamps_.write(cmd_) >= 0) {
        labels_.push_back(label);
        std::string v;
        for (const std::string& d : stage_dispatched_) v += (v.empty() ? "" : ", ") + d;
        stage_variants_.push_back(v);
    }
    stage_dispatched_.clear();
}

std::vector<std::pair<std::string, std::string>> CommandSequence::stage_variants() const {
    std::vector<std::pair<std::string, std::string>> out;
    for (size_t i = 0; i < labels_.size(); ++i) out.emplace_back(labels_[i], stage_variants_[i]);
    return out;
}

void CommandSequence::end() {
    require(recording_, "CommandSequence::end without begin");
    // Shader and transfer writes become visible to the host after the fence.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT | VK_ACCESS_TRANSFER_READ_BIT;
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0, nullptr, 0,
                         nullptr);
    OFFNET_VK(vkEndCommandBuffer(cmd_));
    recording_ = false;
    recorded_ = true;
    ctx_.throw_if_validation_failed();
}

void CommandSequence::submit_and_wait() {
    submit();
    wait();
}

void CommandSequence::submit() {
    require(recorded_ && !recording_, "submit of a CommandSequence that was not recorded (begin/end)");
    if (in_flight_) wait();
    fence_.reset();
    VkSubmitInfo si{VK_STRUCTURE_TYPE_SUBMIT_INFO};
    si.commandBufferCount = 1;
    si.pCommandBuffers = &cmd_;
    ctx_.submit(si, fence_.handle());
    in_flight_ = true;
}

void CommandSequence::wait() {
    require(in_flight_, "wait on a CommandSequence with no submission in flight");
    // A timeout or a lost device throws and leaves the sequence in flight: after a timeout the
    // next wait() (or submit, begin) waits again; after a loss every use throws DeviceLost.
    fence_.wait();
    in_flight_ = false;
    ctx_.throw_if_validation_failed();
}

std::vector<std::pair<std::string, double>> CommandSequence::stage_times_ms() const {
    require(!in_flight_, "stage times of a CommandSequence still in flight (wait() first)");
    std::vector<std::pair<std::string, double>> out;
    auto ms = timestamps_.read_ms();
    for (size_t i = 0; i < labels_.size() && i + 1 < ms.size(); ++i) out.emplace_back(labels_[i], ms[i + 1] - ms[i]);
    return out;
}

}  // namespace offnet::vk
