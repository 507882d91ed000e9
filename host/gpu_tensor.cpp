#include "host/gpu_tensor.hpp"

#include <algorithm>

#include "offnet/error.hpp"

namespace offnet::gpu {

GpuTensor empty(Gpu& gpu, std::vector<int64_t> shape, const std::string& name) {
    GpuTensor t;
    t.shape = std::move(shape);
    t.buffer = std::make_shared<vk::Buffer>(gpu.ctx, static_cast<VkDeviceSize>(t.numel()) * sizeof(float), name);
    return t;
}

GpuTensor upload(Gpu& gpu, const Tensor& t, const std::string& name) {
    GpuTensor g = empty(gpu, t.shape, name);
    g.buffer->upload(t.ptr(), t.bytes());
    return g;
}

void upload_into(const Tensor& t, GpuTensor& dst) {
    require(t.shape == dst.shape, "upload of a " + t.shape_str() + " tensor into GPU tensor '" + dst.buffer->name() +
                                      "' of shape " + shape_to_string(dst.shape));
    dst.buffer->upload(t.ptr(), t.bytes());
}

Tensor download(const GpuTensor& t) {
    Tensor out(t.shape);
    t.buffer->download(out.ptr(), out.bytes());
    return out;
}

Grid grid_for(uint64_t n, uint32_t local_size) {
    // 1-D grids only, at most 65535 groups; shaders loop over the rest (OFFNET_FOR_EACH_INDEX).
    uint64_t groups = (n + local_size - 1) / local_size;
    return {static_cast<uint32_t>(std::clamp<uint64_t>(groups, 1, 65535)), 1};
}

}  // namespace offnet::gpu
