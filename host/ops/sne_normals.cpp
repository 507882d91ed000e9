#include <cmath>

#include "host/ops/sensor_ops.hpp"
#include "params/sne_normals.h"

namespace offnet::gpu {

void sne_normals(vk::CommandSequence& seq, const GpuTensor& depth, CameraIntrinsics intr, bool shift_cy_by_8,
                 const GpuTensor& normals, SneOptions opts) {
    require(depth.shape.size() == 2 && depth.numel() > 0,
            "sne_normals: expected an [H, W] depth, got " + shape_to_string(depth.shape));
    require(normals.numel() == 3 * depth.numel(),
            "sne_normals: output " + shape_to_string(normals.shape) + " does not hold 3 x H x W values");
    require(std::isfinite(intr.fx) && std::isfinite(intr.fy) && std::isfinite(intr.cx) && std::isfinite(intr.cy) &&
                intr.fx > 0 && intr.fy > 0,
            "sne_normals: intrinsics must be finite with fx, fy > 0");
    const uint32_t flags = (shift_cy_by_8 ? SNE_SHIFT_CY : 0u) |
                           (opts.gradient == SneGradient::TwoTap ? SNE_TWO_TAP : 0u) |
                           (opts.mask_nonpositive_y ? SNE_MASK_Y : 0u);
    params::SneNormalsParams p{static_cast<uint32_t>(depth.dim(1)),
                               static_cast<uint32_t>(depth.dim(0)),
                               intr.fx,
                               intr.fy,
                               intr.cx,
                               intr.cy,
                               flags,
                               0u};
    // 4 pixels per invocation and vec4 stores where every plane is a whole number of vec4s
    // (1280x720 ORFD frames; KITTI's 1242x375 takes the per-pixel shader).
    const bool vec4 = depth.numel() % 4 == 0;
    const vk::PipelineDesc desc{vec4 ? "sne_normals_vec4" : "sne_normals",
                                std::vector<VkDescriptorType>(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                                sizeof(p),
                                {}};
    Grid g = grid_for(static_cast<uint64_t>(depth.numel()) / (vec4 ? 4 : 1), 128);
    seq.dispatch(desc, {depth.read(), normals.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
