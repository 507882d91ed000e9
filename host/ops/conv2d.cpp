#include "host/ops/gpu_ops.hpp"
#include "params/conv2d.h"

namespace offnet::gpu {

void conv2d(vk::CommandSequence& seq, const Conv2dShape& s, const GpuTensor& x, const GpuTensor& w,
            const GpuTensor* bias, const GpuTensor& y) {
    require(s.groups >= 1 && s.cin % s.groups == 0 && s.cout % s.groups == 0,
            "conv2d: channels " + std::to_string(s.cin) + " -> " + std::to_string(s.cout) +
                " are not divisible by groups = " + std::to_string(s.groups));
    require(s.stride_y >= 1 && s.stride_x >= 1 && s.kernel_h >= 1 && s.kernel_w >= 1 && s.pad_y >= 0 && s.pad_x >= 0,
            "conv2d: kernel and stride must be >= 1, padding >= 0");
    require(s.out_h() >= 1 && s.out_w() >= 1,
            "conv2d: input " + std::to_string(s.in_h) + "x" + std::to_string(s.in_w) + " is smaller than the kernel");
    require(x.numel() == int64_t(s.cin) * s.in_h * s.in_w,
            "conv2d: input " + shape_to_string(x.shape) + " does not hold Cin x H x W values");
    require(w.numel() == int64_t(s.cout) * (s.cin / s.groups) * s.kernel_h * s.kernel_w,
            "conv2d: weight " + shape_to_string(w.shape) + " is not [Cout, Cin/groups, KH, KW]");
    require(!bias || bias->numel() == s.cout, "conv2d: bias must have Cout values");
    const int64_t outputs = int64_t(s.cout) * s.out_h() * s.out_w();
    require(y.numel() == outputs,
            "conv2d: output " + shape_to_string(y.shape) + " does not hold " + std::to_string(outputs) + " values");
    params::Conv2dParams p{};
    p.cin = s.cin;
    p.in_h = s.in_h;
    p.in_w = s.in_w;
    p.cout = s.cout;
    p.out_h = s.out_h();
    p.out_w = s.out_w();
    p.kernel_h = s.kernel_h;
    p.kernel_w = s.kernel_w;
    p.stride_y = s.stride_y;
    p.stride_x = s.stride_x;
    p.pad_y = s.pad_y;
    p.pad_x = s.pad_x;
    p.groups = s.groups;
    p.flags = (bias ? CONV2D_HAS_BIAS : 0u) | (s.input_hwc ? CONV2D_INPUT_HWC : 0u) |
              (s.output_hwc ? CONV2D_OUTPUT_HWC : 0u) | (s.gelu ? CONV2D_GELU : 0u);
    vk::PipelineDesc desc{"conv2d", std::vector<VkDescriptorType>(4, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER), sizeof(p), {}};
    Grid g = grid_for(static_cast<uint64_t>(outputs), 128);
    seq.dispatch(desc, {x.read(), w.read(), (bias ? *bias : w).read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
