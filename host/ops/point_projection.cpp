#include <cstring>

#include "host/ops/sensor_ops.hpp"
#include "params/point_projection.h"

namespace offnet::gpu {
namespace {
constexpr VkDeviceSize kHeaderBytes = 16;  // uint n + 3 pad words
}

PointBuffer point_buffer(Gpu& gpu, uint32_t capacity, const std::string& name) {
    require(capacity > 0, "point_buffer '" + name + "': capacity must be positive");
    PointBuffer b;
    b.capacity = capacity;
    b.buffer = std::make_shared<vk::Buffer>(gpu.ctx, kHeaderBytes + VkDeviceSize(capacity) * 3 * sizeof(float), name);
    const uint32_t zero[4] = {0, 0, 0, 0};
    b.buffer->upload(zero, sizeof zero);
    return b;
}

void upload_points(const PointCloud& cloud, PointBuffer& dst) {
    require(cloud.xyz.size() % 3 == 0, "upload_points: PointCloud.xyz size is not a multiple of 3");
    require(cloud.size() <= dst.capacity, "upload_points: " + std::to_string(cloud.size()) +
                                              " points do not fit the buffer '" + dst.buffer->name() + "' of " +
                                              std::to_string(dst.capacity));
    const uint32_t header[4] = {static_cast<uint32_t>(cloud.size()), 0, 0, 0};
    dst.buffer->upload(header, sizeof header);
    if (!cloud.xyz.empty()) dst.buffer->upload(cloud.xyz.data(), cloud.xyz.size() * sizeof(float), kHeaderBytes);
}

void point_projection(vk::CommandSequence& seq, const ProjectionParams& pp, const PointBuffer& points,
                      const GpuTensor& keys, const GpuTensor& sparse) {
    require(pp.width > 0 && pp.height > 0, "point_projection: image size must be positive");
    const int64_t pixels = int64_t(pp.width) * pp.height;
    require(keys.numel() == pixels && sparse.numel() == pixels,
            "point_projection: keys " + shape_to_string(keys.shape) + " / sparse " + shape_to_string(sparse.shape) +
                " do not hold " + std::to_string(pp.width) + "x" + std::to_string(pp.height) + " pixels");
    params::PointProjectionParams p{};
    std::memcpy(p.M, pp.M, sizeof p.M);
    std::memcpy(p.keep_row, pp.keep_row, sizeof p.keep_row);
    p.width = static_cast<uint32_t>(pp.width);
    p.height = static_cast<uint32_t>(pp.height);
    const vk::PipelineDesc desc{division_variant(seq, "point_projection"),
                                std::vector<VkDescriptorType>(3, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                                sizeof(p),
                                {}};
    const vk::BufferRef pts{points.buffer.get(), vk::Access::Read};
    seq.fill_zero(*keys.buffer);
    p.mode = POINT_PROJECTION_PROJECT;
    Grid g = grid_for(points.capacity, 128);
    seq.dispatch(desc, {pts, keys.read_write(), sparse.read()}, &p, g.x, g.y);
    p.mode = POINT_PROJECTION_RESOLVE;
    g = grid_for(static_cast<uint64_t>(pixels), 128);
    seq.dispatch(desc, {pts, keys.read(), sparse.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
