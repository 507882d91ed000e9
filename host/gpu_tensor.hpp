// GpuTensor: a float32 tensor living in a device buffer (shape + buffer), and Gpu: the device
// context with its pipeline cache. Upload/download copy between Tensor and GpuTensor.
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

struct GpuTensor {
    std::shared_ptr<vk::Buffer> buffer;
    std::vector<int64_t> shape;

    int64_t numel() const { return shape_numel(shape); }
    int64_t dim(int i) const { return shape.at(static_cast<size_t>(i < 0 ? static_cast<int>(shape.size()) + i : i)); }
    vk::BufferRef read() const { return {buffer.get(), vk::Access::Read}; }
    vk::BufferRef write() const { return {buffer.get(), vk::Access::Write}; }
    vk::BufferRef read_write() const { return {buffer.get(), vk::Access::ReadWrite}; }
};

GpuTensor empty(Gpu& gpu, std::vector<int64_t> shape, const std::string& name);
GpuTensor upload(Gpu& gpu, const Tensor& t, const std::string& name);
void upload_into(const Tensor& t, GpuTensor& dst);
Tensor download(const GpuTensor& t);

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
