#include "host/ops/gpu_ops.hpp"
#include "params/dwconv_vec4.h"

namespace offnet::gpu {

void dwconv_vec4(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& w_taps, const GpuTensor& bias,
                 int channels, int height, int width, int kernel, bool gelu, const GpuTensor& y) {
    require(channels % 4 == 0, "dwconv_vec4: channels must be a multiple of 4, got " + std::to_string(channels));
    require(kernel >= 1 && kernel % 2 == 1, "dwconv_vec4: kernel must be odd (same-size output)");
    const int64_t n = int64_t(height) * width * channels;
    require(x.numel() == n && y.numel() == n, "dwconv_vec4: input/output do not hold H*W*C values");
    require(w_taps.shape == std::vector<int64_t>{int64_t(kernel) * kernel, channels},
            "dwconv_vec4: weight must be in taps layout [K*K, C], got " + shape_to_string(w_taps.shape));
    require(bias.numel() == channels, "dwconv_vec4: bias must have C values");
    params::DwConvVec4Params p{static_cast<uint32_t>(channels), static_cast<uint32_t>(height),
                               static_cast<uint32_t>(width),    static_cast<uint32_t>(kernel),
                               static_cast<uint32_t>(kernel / 2), gelu ? DWCONV_GELU : 0u, 0, 0};
    vk::PipelineDesc desc{variant_for_output("dwconv_vec4", y),
                          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                          sizeof(p),
                          {static_cast<uint32_t>(kernel)}};
    const uint64_t strips = uint64_t(height) * ((width + 3) / 4) * (channels / 4);  // STRIP = 4 in the shader
    Grid g = grid_for(strips, 64);
    seq.dispatch(desc, {x.read(), w_taps.read(), bias.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
