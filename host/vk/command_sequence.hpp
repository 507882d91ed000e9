// CommandSequence: records dispatches and copies into one command buffer that can be submitted
// many times (record once per input size, replay per frame). Barriers are derived from each
// buffer's last access: a dispatch that reads a buffer written since the last barrier, or writes
// a buffer read or written since then, gets a memory barrier first; nothing is hard-coded per op.
#pragma once
#include <vulkan/vulkan.h>

#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "host/vk/command_pool.hpp"
#include "host/vk/fence.hpp"
#include "host/vk/pipeline.hpp"
#include "host/vk/query_pool.hpp"
#include "offnet/device.hpp"

namespace offnet::vk {

class Buffer;
class VulkanContext;

enum class Access { Read, Write, ReadWrite };

struct BufferRef {
    const Buffer* buffer = nullptr;
    Access access = Access::Read;
    VkDeviceSize offset = 0;
    VkDeviceSize range = VK_WHOLE_SIZE;  // bytes from offset; VK_WHOLE_SIZE = to the end
    // Format of the view when the binding is a VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER: RGBA32F
    // (float tensors), RGBA16F (fp16 storage: texelFetch still returns a vec4 of floats) or
    // RGBA32UI (integer tables, read with a utextureBuffer).
    VkFormat texel_format = VK_FORMAT_R32G32B32A32_SFLOAT;
    // The buffer holds binary16 values (an fp16-stored tensor). As a storage-buffer binding it may
    // only be written, and only by a pipeline marked PipelineDesc::writes_half (which writes
    // packed halves); every storage write of such a pipeline must be such a buffer.
    bool half_storage = false;
};
// A binding whose PipelineDesc type is VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER is read through a
// buffer view of BufferRef::texel_format (texelFetch: one 4-component texel each). lavapipe runs
// texel fetches through its vectorised sampler path, several times faster than storage-buffer
// loads with varying addresses.

// A read-only binding of `buffer` viewed as RGBA32UI texels (an integer table read with a
// utextureBuffer).
inline BufferRef uint_texels(const Buffer& buffer) {
    BufferRef r{&buffer, Access::Read};
    r.texel_format = VK_FORMAT_R32G32B32A32_UINT;
    return r;
}

class CommandSequence {
public:
    CommandSequence(VulkanContext& ctx, PipelineCache& pipelines, uint32_t max_timestamps = 512);
    ~CommandSequence();
    CommandSequence(const CommandSequence&) = delete;
    CommandSequence& operator=(const CommandSequence&) = delete;

    void begin();  // starts a new recording (drops the previous one)
    // Binds `buffers` as bindings 0..n-1 (storage buffers), pushes `push` and dispatches.
    void dispatch(const PipelineDesc& desc, const std::vector<BufferRef>& buffers, const void* push, uint32_t groups_x,
                  uint32_t groups_y = 1, uint32_t groups_z = 1);
    void copy(const Buffer& src, const Buffer& dst, VkDeviceSize bytes, VkDeviceSize src_offset = 0,
              VkDeviceSize dst_offset = 0);
    void fill_zero(const Buffer& dst);
    // Ends the current stage: a timestamp labelled `label` covers the work since the previous mark.
    void mark(const std::string& label);
    void end();
    void submit_and_wait();
    // submit() then wait(): the host can work while the device runs the sequence. A sequence
    // with a submission in flight is waited for before it is re-submitted, re-recorded or freed.
    // wait() throws the context's validation messages, which may come from another thread's
    // work on the same device.
    void submit();
    void wait();
    bool in_flight() const { return in_flight_; }
    bool recording() const { return recording_; }
    VulkanContext& context() const { return ctx_; }
    size_t dispatch_count() const { return dispatches_; }
    // Variant choices for the ops recorded from now on (starts as the device's, DeviceOptions::tuning).
    const KernelTuning& tuning() const { return tuning_; }
    void set_tuning(const KernelTuning& tuning) { tuning_ = tuning; }
    // The shader variants dispatched since begin(), by registry name (e.g. "gemm_vec4_r16c4").
    const std::set<std::string>& dispatched_variants() const { return dispatched_; }
    // `name` ran, in either input form (`name` or its storage-buffer form `name`_ssbo).
    bool dispatched_variant(const std::string& name) const {
        return dispatched_.count(name) > 0 || dispatched_.count(name + "_ssbo") > 0;
    }
    std::string dispatched_variants_str() const;
    size_t barrier_count() const { return barriers_; }

    // (label, milliseconds) per mark() of the last submission; empty without timestamp support.
    std::vector<std::pair<std::string, double>> stage_times_ms() const;
    // (label, the variants dispatched since the previous mark, "a, b") per mark(), as stage_times_ms().
    std::vector<std::pair<std::string, std::string>> stage_variants() const;

private:
    // The form of `desc` that reads its inputs as the device allows (KernelTuning::input_binding):
    // desc itself, or its "_ssbo" variant with storage-buffer bindings (common.glsl).
    PipelineDesc input_form(const PipelineDesc& desc, const std::vector<BufferRef>& buffers);
    bool texel_views_fit(const PipelineDesc& desc, const std::vector<BufferRef>& buffers);
    VkDescriptorSet allocate_set(VkDescriptorSetLayout layout);
    void reset_descriptor_pools();
    VkBufferView texel_view(const Buffer& buffer, VkDeviceSize offset, VkDeviceSize range, VkFormat format);
    // Keeps `buffer` alive while this sequence holds commands that use it (shared_ptr-owned
    // buffers; see held_).
    void hold(const Buffer& buffer);

    struct BufferState {
        bool written = false;  // written since the last barrier
        bool read = false;     // read since the last barrier
    };

    VulkanContext& ctx_;
    PipelineCache& pipelines_;
    CommandPool pool_;
    Fence fence_;
    TimestampQueryPool timestamps_;
    VkCommandBuffer cmd_ = VK_NULL_HANDLE;
    std::vector<VkDescriptorPool> descriptor_pools_;
    std::vector<VkBufferView> texel_views_;  // views for texel-buffer bindings
    uint32_t sets_in_last_pool_ = 0;
    std::map<VkBuffer, BufferState> states_;
    // Every shared_ptr-owned buffer the recorded commands use: the owner (a network's members, in
    // whatever order they are destroyed) cannot free one under work still in flight, also after
    // a fence timeout. Released when the sequence is re-recorded or destroyed, after its work.
    std::map<const Buffer*, std::shared_ptr<const Buffer>> held_;
    std::vector<std::string> labels_;
    std::vector<std::string> stage_variants_;  // per label: the variants of its stage
    std::set<std::string> stage_dispatched_;   // variants since the last mark
    bool recording_ = false;
    bool recorded_ = false;
    bool in_flight_ = false;
    size_t dispatches_ = 0;
    KernelTuning tuning_;
    std::set<std::string> dispatched_;
    size_t barriers_ = 0;
};

}  // namespace offnet::vk
