#include "host/ops/gpu_ops.hpp"
#include "params/dwconv_vec4.h"

namespace offnet::gpu {

Tensor dwconv_vec4_weight_layout(const Tensor& w) {
    require(w.rank() == 4 && w.shape[1] == 1,
            "dwconv_vec4_weight_layout: weight must be [C, 1, K, K], got " + w.shape_str());
    const int64_t c = w.shape[0], taps = w.shape[2] * w.shape[3];
    Tensor t({taps, c});
    for (int64_t ch = 0; ch < c; ++ch)
        for (int64_t k = 0; k < taps; ++k) t.data[k * c + ch] = w.data[ch * taps + k];
    return t;
}

void dwconv_vec4(vk::CommandSequence& seq, const DwconvShape& shape, const GpuTensor& x, const GpuTensor& w_taps,
                 const GpuTensor& bias, const GpuTensor& y) {
    const int channels = shape.channels, height = shape.height, width = shape.width, kernel = shape.kernel;
    const bool gelu = shape.gelu;
    require(channels % 4 == 0, "dwconv_vec4: channels must be a multiple of 4, got " + std::to_string(channels));
    require(kernel >= 1 && kernel % 2 == 1, "dwconv_vec4: kernel must be odd (same-size output)");
    const int64_t n = int64_t(height) * width * channels;
    require(x.numel() == n && y.numel() == n, "dwconv_vec4: input/output do not hold H*W*C values");
    require(w_taps.shape == std::vector<int64_t>{int64_t(kernel) * kernel, channels},
            "dwconv_vec4: weight must be in taps layout [K*K, C], got " + shape_to_string(w_taps.shape));
    require(bias.numel() == channels, "dwconv_vec4: bias must have C values");
    params::DwConvVec4Params p{static_cast<uint32_t>(channels),
                               static_cast<uint32_t>(height),
                               static_cast<uint32_t>(width),
                               static_cast<uint32_t>(kernel),
                               static_cast<uint32_t>(kernel / 2),
                               gelu ? DWCONV_GELU : 0u,
                               0,
                               0};
    // 3x3 (every MiT Mix-FFN): tiles of 4 x 4 pixels, 2.8 texel fetches a pixel instead of the
    // strips' 6.75 (1.2x on lavapipe, shaders/dwconv_vec4.comp); other sizes take the strips.
    const bool tiled = kernel == 3;
    // Two channel groups an invocation, each pixel's two texels one store, where the device has
    // shaderInt64 and C % 8 == 0 (every Mix-FFN): stores were 37% of the tiled kernel's time.
    const bool pair = tiled && channels % 8 == 0 && seq.context().info().int64;
    const vk::PipelineDesc desc =
        output_pipeline(pair    ? "dwconv_vec4_t4_pair"
                        : tiled ? "dwconv_vec4_t4"
                                : "dwconv_vec4",
                        y,
                        {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                         VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        sizeof(p), {static_cast<uint32_t>(kernel)});
    // Work items: strips of 4 pixels, or tiles of 4 rows of such strips (STRIP, TILE_ROWS = 4).
    const uint64_t rows = tiled ? (height + 3) / 4 : height;
    const uint64_t items = rows * ((width + 3) / 4) * (channels / (pair ? 8 : 4));
    Grid g = grid_for(items, 64);
    seq.dispatch(desc, {x.read(), w_taps.read(), bias.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
