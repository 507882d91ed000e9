// space_to_depth: dispatcher of shaders/space_to_depth.comp and the matching conv weight.
#include "host/ops/gpu_ops.hpp"
#include "params/space_to_depth.h"

namespace offnet::gpu {

SpaceToDepthShape space_to_depth_for_conv(int height, int width, int kernel, int stride, int pad) {
    require(kernel >= 1 && stride >= 1 && pad >= 0, "space_to_depth_for_conv: bad conv geometry");
    const int out_h = (height + 2 * pad - kernel) / stride + 1, out_w = (width + 2 * pad - kernel) / stride + 1;
    require(out_h >= 1 && out_w >= 1, "space_to_depth_for_conv: input smaller than the kernel");
    const int taps = (kernel + stride - 1) / stride;
    return {stride, pad, out_h + taps - 1, out_w + taps - 1, taps};
}

void space_to_depth(vk::CommandSequence& seq, const GpuTensor& x, int channels, int height, int width,
                    const SpaceToDepthShape& s, const GpuTensor& y) {
    require(channels >= 1, "space_to_depth: no channels");
    require(x.numel() == int64_t(channels) * height * width && !x.half(),
            "space_to_depth: input must be a float32 [" + std::to_string(channels) + ", " + std::to_string(height) +
                ", " + std::to_string(width) + "] image");
    require(s.block >= 1 && s.blocks_h >= 1 && s.blocks_w >= 1, "space_to_depth: empty block map");
    const int token_width = space_to_depth_token_width(channels, s.block);
    const int64_t texels = int64_t(s.blocks_h) * s.blocks_w * (token_width / 4);
    require(y.numel() == texels * 4 && !y.half(),
            "space_to_depth: output must be float32 [" + std::to_string(int64_t(s.blocks_h) * s.blocks_w) + ", " +
                std::to_string(token_width) + "], got " + shape_to_string(y.shape));
    params::SpaceToDepthParams p{static_cast<uint32_t>(channels),   static_cast<uint32_t>(height),
                                 static_cast<uint32_t>(width),      static_cast<uint32_t>(s.block),
                                 static_cast<uint32_t>(s.pad),      static_cast<uint32_t>(s.blocks_h),
                                 static_cast<uint32_t>(s.blocks_w), static_cast<uint32_t>(token_width)};
    vk::PipelineDesc desc{"space_to_depth",
                          std::vector<VkDescriptorType>(2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER),
                          sizeof(p),
                          {}};
    const Grid g = grid_for(static_cast<uint64_t>(texels), 64);
    seq.dispatch(desc, {x.read(), y.write()}, &p, g.x, g.y);
}

int space_to_depth_token_width(int channels, int block) { return (block * block * channels + 3) / 4 * 4; }

Tensor space_to_depth_conv_weight(const Tensor& w, int block) {
    require(w.rank() == 4 && w.shape[2] == w.shape[3],
            "space_to_depth_conv_weight: weight must be [Cout, Cin, K, K], got " + w.shape_str());
    require(block >= 1, "space_to_depth_conv_weight: block must be positive");
    const int64_t co = w.shape[0], ci = w.shape[1], k = w.shape[2];
    const int64_t taps = (k + block - 1) / block, cin_s2d = space_to_depth_token_width(int(ci), block);
    // Tap (ty, tx), value (dy*block + dx)*Cin + c of the taps x taps conv is tap (ty*block + dy,
    // tx*block + dx), channel c of the original; past the original kernel, and the token's
    // padding to a multiple of 4, it is 0.
    Tensor out({co, cin_s2d, taps, taps});
    for (int64_t o = 0; o < co; ++o)
        for (int64_t ty = 0; ty < taps; ++ty)
            for (int64_t tx = 0; tx < taps; ++tx)
                for (int64_t dy = 0; dy < block; ++dy)
                    for (int64_t dx = 0; dx < block; ++dx)
                        for (int64_t c = 0; c < ci; ++c) {
                            const int64_t ky = ty * block + dy, kx = tx * block + dx;
                            if (ky >= k || kx >= k) continue;
                            const int64_t cs = (dy * block + dx) * ci + c;
                            out.data[((o * cin_s2d + cs) * taps + ty) * taps + tx] =
                                w.data[((o * ci + c) * k + ky) * k + kx];
                        }
    return out;
}

}  // namespace offnet::gpu
