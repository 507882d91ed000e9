#include "host/ops/gpu_ops.hpp"
#include "params/decoder_head.h"

namespace offnet::gpu {

DecoderHeadWeights decoder_head_weight_layout(const Tensor& w, const Tensor& b) {
    require(w.rank() == 4 && w.shape[2] == 1 && w.shape[3] == 1 && b.numel() == w.shape[0],
            "decoder_head_weight_layout: weight must be [classes, D, 1, 1] with [classes] bias, got " + w.shape_str());
    const int64_t classes = w.shape[0], d = w.shape[1];
    require(classes <= 4, "decoder_head_weight_layout: at most 4 classes supported, got " + std::to_string(classes));
    DecoderHeadWeights out{Tensor({d, 4}), Tensor({4})};
    for (int64_t c = 0; c < classes; ++c) {
        out.pred_bias.data[c] = b.data[c];
        for (int64_t k = 0; k < d; ++k) out.pred.data[k * 4 + c] = w.data[c * d + k];
    }
    return out;
}

void decoder_head(vk::CommandSequence& seq, const GpuTensor& z1, int height, int width, const GpuTensor* const low[3],
                  const int low_h[3], const int low_w[3], const GpuTensor& pred, const GpuTensor& pred_bias,
                  const GpuTensor& logits) {
    require(height >= 1 && width >= 1, "decoder_head: empty output grid");
    require(z1.shape.size() == 2 && z1.shape[0] == int64_t(height) * width,
            "decoder_head: z1 must be [h*w, C] tokens for " + std::to_string(width) + "x" + std::to_string(height) +
                ", got " + shape_to_string(z1.shape));
    const int64_t c = z1.shape[1];
    require(c % 4 == 0, "decoder_head: C must be a multiple of 4, got " + std::to_string(c));
    params::DecoderHeadParams p{};
    p.height = static_cast<uint32_t>(height);
    p.width = static_cast<uint32_t>(width);
    p.channels = static_cast<uint32_t>(c);
    for (int i = 0; i < 3; ++i) {
        require(low[i] && low_h[i] >= 1 && low_w[i] >= 1 &&
                    low[i]->shape == std::vector<int64_t>{int64_t(low_h[i]) * low_w[i], c},
                "decoder_head: low-resolution map " + std::to_string(i + 2) + " must be [h*w, " + std::to_string(c) +
                    "] tokens");
        p.low_h[i] = static_cast<uint32_t>(low_h[i]);
        p.low_w[i] = static_cast<uint32_t>(low_w[i]);
    }
    require(pred.shape == std::vector<int64_t>{c, 4},
            "decoder_head: prediction weight must be [C, 4], got " + shape_to_string(pred.shape));
    require(pred_bias.numel() == 4, "decoder_head: prediction bias must have 4 values");
    require(logits.numel() == int64_t(height) * width * 4, "decoder_head: logits must be [h*w, 4]");
    std::vector<VkDescriptorType> types(6, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER);
    types.push_back(VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
    vk::PipelineDesc desc{"decoder_head", types, sizeof(p), {}};
    Grid g = grid_for(uint64_t(height) * width, 64);
    seq.dispatch(desc,
                 {z1.read(), low[0]->read(), low[1]->read(), low[2]->read(), pred.read(), pred_bias.read(),
                  logits.write()},
                 &p, g.x, g.y);
}

}  // namespace offnet::gpu
