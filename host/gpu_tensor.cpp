#include "host/gpu_tensor.hpp"

#include <algorithm>

#include "core/half_float.hpp"
#include "offnet/error.hpp"

namespace offnet::gpu {

GpuTensor empty(Gpu& gpu, std::vector<int64_t> shape, const std::string& name, Storage storage) {
    GpuTensor t;
    t.shape = std::move(shape);
    t.storage = storage;
    require(!t.half() || t.numel() % 4 == 0, "fp16 tensor '" + name + "' of shape " + shape_to_string(t.shape) +
                                                 " is not a whole number of 4-value texels");
    t.buffer = std::make_shared<vk::Buffer>(gpu.ctx, static_cast<VkDeviceSize>(t.numel()) * t.element_bytes(), name);
    return t;
}

GpuTensor upload(Gpu& gpu, const Tensor& t, const std::string& name, Storage storage) {
    GpuTensor g = empty(gpu, t.shape, name, storage);
    upload_into(t, g);
    return g;
}

void upload_into(const Tensor& t, GpuTensor& dst) {
    require(t.shape == dst.shape, "upload of a " + t.shape_str() + " tensor into GPU tensor '" + dst.buffer->name() +
                                      "' of shape " + shape_to_string(dst.shape));
    if (!dst.half()) {
        dst.buffer->upload(t.ptr(), t.bytes());
        return;
    }
    std::vector<uint16_t> h(t.data.size());
    for (size_t i = 0; i < h.size(); ++i) h[i] = float_to_half(t.data[i]);
    dst.buffer->upload(h.data(), h.size() * sizeof(uint16_t));
}

Tensor download(const GpuTensor& t) {
    Tensor out(t.shape);
    if (!t.half()) {
        t.buffer->download(out.ptr(), out.bytes());
        return out;
    }
    std::vector<uint16_t> h(out.data.size());
    t.buffer->download(h.data(), h.size() * sizeof(uint16_t));
    for (size_t i = 0; i < h.size(); ++i) out.data[i] = half_to_float(h[i]);
    return out;
}

GpuTensor view_as(const GpuTensor& t, std::vector<int64_t> shape) {
    GpuTensor v = t;
    v.shape = std::move(shape);
    require(v.numel() % 4 == 0 && VkDeviceSize(v.numel()) * v.element_bytes() <= t.buffer->size(),
            "view of " + shape_to_string(v.shape) + " does not fit buffer '" + t.buffer->name() + "'");
    v.view_bytes = VkDeviceSize(v.numel()) * v.element_bytes();
    return v;
}

vk::PipelineDesc output_pipeline(const std::string& shader, const GpuTensor& out,
                                 std::vector<VkDescriptorType> bindings, uint32_t push_constant_bytes,
                                 std::vector<uint32_t> spec_constants) {
    vk::PipelineDesc desc{out.half() ? shader + "_f16" : shader, std::move(bindings), push_constant_bytes,
                          std::move(spec_constants)};
    desc.writes_half = out.half();
    return desc;
}

Grid grid_for(uint64_t n, uint32_t local_size) {
    // 1-D grids only, at most 65535 groups; shaders loop over the rest (OFFNET_FOR_EACH_INDEX).
    uint64_t groups = (n + local_size - 1) / local_size;
    return {static_cast<uint32_t>(std::clamp<uint64_t>(groups, 1, 65535)), 1};
}

bool compact_register_blocks(const KernelTuning& tuning, const DeviceInfo& device) {
    const std::string& forms = tuning.register_blocks;
    require(forms.empty() || forms == "large" || forms == "compact",
            "kernel tuning: register blocks '" + forms + "' are unknown (expected large or compact)");
    if (forms.empty()) return device.driver_name != "llvmpipe";
    return forms == "compact";
}

bool compact_register_blocks(const vk::CommandSequence& seq) {
    return compact_register_blocks(seq.tuning(), seq.context().info());
}

}  // namespace offnet::gpu
