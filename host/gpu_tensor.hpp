// GpuTensor: a tensor living in a device buffer (shape + buffer), stored as float32 or, for the
// fp16-storage path, as binary16 (arithmetic in shaders stays float32); and Gpu: the device
// context with its pipeline cache. Upload/download copy (and convert) between Tensor and GpuTensor.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "host/vk/buffer.hpp"
#include "host/vk/command_sequence.hpp"
#include "host/vk/context.hpp"
#include "host/vk/pipeline.hpp"
#include "offnet/tensor.hpp"

namespace offnet::gpu {

struct Gpu {
    explicit Gpu(const DeviceOptions& options = {}) : ctx(options), pipelines(ctx) {}
    vk::VulkanContext ctx;
    vk::PipelineCache pipelines;
};

// How a tensor's elements are stored. F16 tensors are read through RGBA16F texel views and
// written only by the `_f16` shader variants (CommandSequence::dispatch checks both).
enum class Storage { F32, F16 };
inline int element_bytes(Storage storage) { return storage == Storage::F16 ? 2 : 4; }

struct GpuTensor {
    std::shared_ptr<vk::Buffer> buffer;
    std::vector<int64_t> shape;
    Storage storage = Storage::F32;
    // Bytes a whole-tensor binding covers: 0 = the whole buffer; a view (view_as) of a larger
    // scratch buffer binds only its own bytes, so binding-size checks see the view's size.
    VkDeviceSize view_bytes = 0;

    int64_t numel() const { return shape_numel(shape); }
    int64_t dim(int i) const { return shape.at(static_cast<size_t>(i < 0 ? static_cast<int>(shape.size()) + i : i)); }
    bool half() const { return storage == Storage::F16; }
    int element_bytes() const { return gpu::element_bytes(storage); }
    double bytes() const { return double(numel()) * element_bytes(); }  // as stored (GB/s accounting)
    vk::BufferRef read() const { return ref(vk::Access::Read); }
    vk::BufferRef write() const { return ref(vk::Access::Write); }
    vk::BufferRef read_write() const { return ref(vk::Access::ReadWrite); }
    // A binding of (part of) the tensor that carries its storage, so dispatch checks it.
    vk::BufferRef ref(vk::Access access, VkDeviceSize offset = 0, VkDeviceSize range = VK_WHOLE_SIZE) const {
        if (offset == 0 && range == VK_WHOLE_SIZE && view_bytes != 0) range = view_bytes;
        vk::BufferRef r{buffer.get(), access, offset, range};
        r.half_storage = half();
        r.texel_format = half() ? VK_FORMAT_R16G16B16A16_SFLOAT : VK_FORMAT_R32G32B32A32_SFLOAT;
        return r;
    }
};

// F16 tensors need a whole number of 4-value texels (numel % 4 == 0).
GpuTensor empty(Gpu& gpu, std::vector<int64_t> shape, const std::string& name, Storage storage = Storage::F32);
GpuTensor upload(Gpu& gpu, const Tensor& t, const std::string& name, Storage storage = Storage::F32);
void upload_into(const Tensor& t, GpuTensor& dst);
Tensor download(const GpuTensor& t);
// The first numel(shape) elements of t's buffer as a tensor of that shape (liveness-based reuse
// of scratch buffers); numel % 4 == 0 so a texel view of it is whole texels.
GpuTensor view_as(const GpuTensor& t, std::vector<int64_t> shape);

// The pipeline of the variant of `shader` that writes `out`'s storage: `shader` itself, or for an
// fp16 tensor its "_f16" variant (shaders/variants.txt), marked PipelineDesc::writes_half.
vk::PipelineDesc output_pipeline(const std::string& shader, const GpuTensor& out,
                                 std::vector<VkDescriptorType> bindings, uint32_t push_constant_bytes,
                                 std::vector<uint32_t> spec_constants = {});

// Whether the kernels recorded into `seq` take their compact register blocks
// (KernelTuning::register_blocks; "" = per device: large on lavapipe, where the unrolled blocks
// were measured, compact on every other driver, whose compiler need not digest them).
bool compact_register_blocks(const vk::CommandSequence& seq);
bool compact_register_blocks(const KernelTuning& tuning, const DeviceInfo& device);

// Work groups for `n` invocations of `local_size` (1-D, capped; see OFFNET_FOR_EACH_INDEX).
struct Grid {
    uint32_t x, y;
};
Grid grid_for(uint64_t n, uint32_t local_size);

// Records into a fresh sequence with `record`, submits it, waits (for tests and one-off ops).
template <class F>
void run_now(Gpu& gpu, F&& record) {
    vk::CommandSequence seq(gpu.ctx, gpu.pipelines);
    seq.begin();
    record(seq);
    seq.end();
    seq.submit_and_wait();
}

}  // namespace offnet::gpu
