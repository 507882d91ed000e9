#include <cstring>

#include "host/ops/sensor_ops.hpp"
#include "params/depth_rasterize.h"

namespace offnet::gpu {
namespace {
constexpr VkDeviceSize kHeaderBytes = 16;  // texel 0: uint n + 3 pad words
constexpr uint32_t kTriWords = DEPTH_RASTERIZE_TRI_TEXELS * 4;
}  // namespace

TriangleBuffer triangle_buffer(Gpu& gpu, uint32_t capacity, const std::string& name) {
    require(capacity > 0, "triangle_buffer '" + name + "': capacity must be positive");
    TriangleBuffer b;
    b.capacity = capacity;
    b.buffer = std::make_shared<vk::Buffer>(gpu.ctx,
                                            kHeaderBytes + VkDeviceSize(capacity) * kTriWords * sizeof(uint32_t), name);
    const uint32_t zero[4] = {0, 0, 0, 0};
    b.buffer->upload(zero, sizeof zero);
    return b;
}

void upload_triangles(const Triangulation& tri, TriangleBuffer& dst) {
    require(tri.triangles.size() <= dst.capacity, "upload_triangles: " + std::to_string(tri.triangles.size()) +
                                                      " triangles do not fit the buffer '" + dst.buffer->name() +
                                                      "' of " + std::to_string(dst.capacity));
    const size_t n = tri.px.size();
    require(tri.py.size() == n && tri.depth.size() == n, "upload_triangles: px/py/depth sizes differ");
    std::vector<uint32_t> words(4 + tri.triangles.size() * kTriWords, 0);
    words[0] = static_cast<uint32_t>(tri.triangles.size());
    uint32_t* w = words.data() + 4;
    for (const auto& t : tri.triangles) {
        for (int k = 0; k < 3; ++k) {
            require(t[k] >= 0 && static_cast<size_t>(t[k]) < n, "upload_triangles: vertex index out of range");
            const int32_t x = static_cast<int32_t>(tri.px[t[k]]), y = static_cast<int32_t>(tri.py[t[k]]);
            std::memcpy(&w[2 * k], &x, 4);
            std::memcpy(&w[2 * k + 1], &y, 4);
            std::memcpy(&w[6 + k], &tri.depth[t[k]], 4);  // words 6, 7, 8: da, db, dc
        }
        w += kTriWords;
    }
    dst.buffer->upload(words.data(), words.size() * sizeof(uint32_t));
}

void depth_rasterize(vk::CommandSequence& seq, const TriangleBuffer& tris, const GpuTensor& owner,
                     const GpuTensor& dense) {
    require(dense.shape.size() == 2 && dense.numel() > 0 && dense.numel() <= (int64_t(1) << 26),
            "depth_rasterize: dense must be [H, W] with at most 2^26 pixels, got " + shape_to_string(dense.shape));
    require(owner.numel() == dense.numel(), "depth_rasterize: owner " + shape_to_string(owner.shape) +
                                                " does not match dense " + shape_to_string(dense.shape));
    params::DepthRasterizeParams p{static_cast<uint32_t>(dense.dim(1)), static_cast<uint32_t>(dense.dim(0)), 0u, 0u};
    const vk::PipelineDesc desc{division_variant(seq, "depth_rasterize"),
                                {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                 VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                sizeof(p),
                                {}};
    const vk::BufferRef t = vk::uint_texels(*tris.buffer);  // three texel fetches per triangle
    seq.fill_zero(*owner.buffer);
    p.mode = DEPTH_RASTERIZE_OWNERS;
    Grid g = grid_for(tris.capacity, 64);
    seq.dispatch(desc, {t, owner.read_write(), dense.read()}, &p, g.x, g.y);
    p.mode = DEPTH_RASTERIZE_INTERPOLATE;
    g = grid_for(static_cast<uint64_t>(dense.numel()), 64);
    seq.dispatch(desc, {t, owner.read(), dense.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
