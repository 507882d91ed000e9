// Vulkan forward pass of FuseNet. Token maps [h*w, C] throughout; every conv in its form
// (blocks::choose_conv_form, with fusenet::conv_use's rules: a vec4 implicit GEMM or Winograd) with
// its BatchNorm folded (blocks::fold_conv_batchnorm) and ReLU in the epilogue; the RGB block's last
// conv also does the fusion in its epilogue: (relu(conv) + depth_k) / 2 (post-add, then halve). The
// 2x2 pools of the RGB stream record each maximum's window offset in 2 bits (maxpool2x2_indices);
// the decoder never stores an unpooled map: each block's first conv reads the unpooled input as it
// reads its input (conv2d_unpool2's im2col, conv2d_winograd_unpool2's input transform). Maps of 64
// channels at full resolution (231 MB at 1280x704) are written in row chunks by the GEMM dispatcher
// (no binding past the device's maxStorageBufferRange). Buffers by liveness, each sized by its
// largest use: two block scratch buffers (a block's convs but its last alternate between them), the
// pooled maps of both streams, and one map buffer that holds in turn the depth block's output, the
// fused map (the RGB block's last conv writes the mean in place: each output reads only its own
// depth value, and the depth stream is pooled first) and the decoder's block outputs. The RGB
// tokens' buffer takes the logits (the tokens are dead after the first conv).
#include <algorithm>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/conv_batchnorm.hpp"
#include "model/blocks/device_conv.hpp"
#include "model/blocks/recorded_model.hpp"
#include "model/fusenet/fusenet_arch.hpp"
#include "model/fusenet/fusenet_models.hpp"
#include "model/net/engine_gpu.hpp"
#include "offnet/error.hpp"

namespace offnet::fusenet {
namespace {

class FuseNetGpu : public blocks::RecordedDeviceModel {
public:
    FuseNetGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options);
    const ModelInfo& info() const override { return info_; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool fp16_storage() const override { return false; }
    Tensor forward(const Tensor& rgb, const Tensor& depth, ModelFeatures* features) override;

private:
    gpu::Gpu& g() { return engine_gpu(engine_); }
    gpu::GpuTensor act(int64_t floats, const std::string& name) {
        gpu::GpuTensor t = gpu::empty(g(), {floats}, name);
        bytes_ += t.buffer->size();
        return t;
    }
    void upload_conv(const StateDict& state, const std::string& conv, const std::string* bn, blocks::ConvUse use);
    // conv `key` (3x3, pad 1) of `in` (h x w stored; with `offsets`: pooled, unpooled to h x w).
    void conv(vk::CommandSequence& s, const std::string& key, const gpu::GpuTensor& in, int h, int w,
              const gpu::GpuTensor& out, const gpu::ConvEpilogue& e, const gpu::GpuTensor* offsets = nullptr,
              int pooled_h = 0, int pooled_w = 0);
    // A CBR block from `in` to `out` through the scratch buffers; `fuse`: the last conv's epilogue
    // is the mean fusion with it; `unpool`: the first conv reads `in` max-unpooled.
    void block(vk::CommandSequence& s, const Block& b, const gpu::GpuTensor& in, int h, int w,
               const gpu::GpuTensor& out, const gpu::GpuTensor* fuse, const gpu::GpuTensor* unpool_offsets,
               int pooled_h, int pooled_w, bool classifier_last);
    void record();

    Engine& engine_;
    ModelInfo info_;
    int width_, height_;
    bool profile_;
    std::map<std::string, blocks::DeviceConv> convs_;
    gpu::GpuTensor in_rgb_, in_depth_, tok_rgb_, tok_depth_, logits_;
    gpu::GpuTensor scratch_[2], maps_, depth_pooled_, rgb_pooled_, offsets_[6];
    gpu::WinogradScratch winograd_;  // one chunk of a Winograd conv's tiles and products
    std::string stage_label_;
};

FuseNetGpu::FuseNetGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options)
    : engine_(engine), info_(model_info(state)), width_(width), height_(height), profile_(options.profile) {
    validate_state_dict(state);
    info_.check_size(width, height);
    require(!options.fp16_storage, "fp16 storage is not implemented for FuseNet (its pooling indices and fused "
                                   "epilogues are float32-only); run it without --fp16-storage");
    for (const char* stream : {"RGB", "DEPTH"})
        for (int k = 1; k <= 5; ++k) {
            const Block b = encoder_block(stream, k);
            for (size_t i = 0; i < b.outs.size(); ++i) {
                const std::string bn = b.bn(i);
                upload_conv(state, b.conv(i), &bn, conv_use(false, false));
            }
        }
    for (int k = 5; k >= 1; --k) {
        const Block b = decoder_block(k, info_.num_classes);
        for (size_t i = 0; i < b.outs.size(); ++i) {
            const std::string bn = b.bn(i);
            upload_conv(state, b.conv(i), k == 1 && i + 1 == b.outs.size() ? nullptr : &bn, conv_use(true, i == 0));
        }
    }
    record();
}

void FuseNetGpu::upload_conv(const StateDict& state, const std::string& conv, const std::string* bn,
                             blocks::ConvUse use) {
    // The classifier (no BatchNorm) goes up as it is.
    const blocks::FoldedConv f =
        bn ? blocks::fold_conv_batchnorm(state, conv, *bn, kBatchNormEps)
           : blocks::FoldedConv{state.tensors.at(conv + ".weight"), state.tensors.at(conv + ".bias")};
    blocks::DeviceConv d = blocks::upload_conv(g(), f, conv, gpu::Storage::F32, use);
    bytes_ += d.weight_bytes();
    convs_[conv] = std::move(d);
}

void FuseNetGpu::conv(vk::CommandSequence& s, const std::string& key, const gpu::GpuTensor& in, int h, int w,
                      const gpu::GpuTensor& out, const gpu::ConvEpilogue& e, const gpu::GpuTensor* offsets,
                      int pooled_h, int pooled_w) {
    const blocks::DeviceConv& c = convs_.at(key);
    gpu::Conv2dShape shape{c.cin, h, w, c.cout, 3, 3, 1, 1, 1, 1, 1};
    shape.input_hwc = shape.output_hwc = true;
    const gpu::GpuTensor y = gpu::view_as(out, {int64_t(h) * w, c.cout});
    const gpu::GpuTensor x = gpu::view_as(in, {int64_t(offsets ? pooled_h * pooled_w : h * w), c.cin});
    blocks::record_conv(s, c, shape, x, y, winograd_, {}, e, {pooled_h, pooled_w, offsets});
    const std::string label = profile_ ? key : stage_label_;
    const double px = double(h) * w;
    flops_[label] += 2.0 * px * c.real_cout * c.real_cin * 9;
    executed_[label] += blocks::executed_conv_flops(c, h, w);
    traffic_[label] += (offsets ? double(pooled_h) * pooled_w : px) * c.cin * 4.0 + px * c.cout * 4.0 +
                       c.weight_bytes() + (e.post_add ? px * c.cout * 4.0 : 0.0);
    if (profile_) s.mark(key);
}

void FuseNetGpu::block(vk::CommandSequence& s, const Block& b, const gpu::GpuTensor& in, int h, int w,
                       const gpu::GpuTensor& out, const gpu::GpuTensor* fuse, const gpu::GpuTensor* unpool_offsets,
                       int pooled_h, int pooled_w, bool classifier_last) {
    const gpu::GpuTensor* src = &in;
    gpu::GpuTensor fuse_view;  // the other stream's map, viewed at this level's shape
    for (size_t i = 0; i < b.outs.size(); ++i) {
        const bool last = i + 1 == b.outs.size();
        const gpu::GpuTensor& dst = last ? out : scratch_[i % 2];
        gpu::ConvEpilogue e{nullptr, !(classifier_last && last), nullptr, false};
        if (last && fuse) {
            const blocks::DeviceConv& c = convs_.at(b.conv(i));
            fuse_view = gpu::view_as(*fuse, {int64_t(h) * w, c.cout});
            e.post_add = &fuse_view;
            e.post_mean = true;
        }
        if (i == 0 && unpool_offsets)
            conv(s, b.conv(i), *src, h, w, dst, e, unpool_offsets, pooled_h, pooled_w);
        else
            conv(s, b.conv(i), *src, h, w, dst, e);
        src = &dst;
    }
}

// The largest use (floats) of each buffer role, from the blocks' shapes at this size: scratch[i % 2]
// takes conv i of a block but its last, `maps` every block's output but the classifier's, the pooled
// buffers the encoder's pooled maps.
struct BufferSizes {
    int64_t scratch[2] = {0, 0};
    int64_t maps = 0, pooled = 0;
};

BufferSizes buffer_sizes(int H, int W, int labels) {
    BufferSizes z;
    const auto add_block = [&](const Block& b, int64_t px, bool has_output_map) {
        for (size_t i = 0; i + 1 < b.outs.size(); ++i)
            z.scratch[i % 2] = std::max(z.scratch[i % 2], px * blocks::round_up4(b.outs[i]));
        if (has_output_map) z.maps = std::max(z.maps, px * blocks::round_up4(b.outs.back()));
    };
    for (int k = 1; k <= 5; ++k) {
        const int64_t px = int64_t(H >> (k - 1)) * (W >> (k - 1));
        for (const char* stream : {"RGB", "DEPTH"}) add_block(encoder_block(stream, k), px, true);
        add_block(decoder_block(k, labels), px, k > 1);
        z.pooled = std::max(z.pooled, px / 4 * blocks::round_up4(encoder_block("RGB", k).outs.back()));
    }
    return z;
}

void FuseNetGpu::record() {
    const int H = height_, W = width_;
    const int64_t HW = int64_t(H) * W;
    const int labels4 = blocks::round_up4(info_.num_classes);
    in_rgb_ = gpu::view_as(act(3 * HW, "rgb"), {1, 3, H, W});
    in_depth_ = gpu::view_as(act(HW, "depth"), {1, 1, H, W});
    const gpu::GpuTensor rgb_then_logits = act(std::max(4, labels4) * HW, "rgb_tokens_then_logits");
    tok_rgb_ = gpu::view_as(rgb_then_logits, {4 * HW});
    logits_ = gpu::view_as(rgb_then_logits, {labels4 * HW});
    tok_depth_ = act(4 * HW, "depth_tokens");
    const BufferSizes sizes = buffer_sizes(H, W, info_.num_classes);
    scratch_[0] = act(sizes.scratch[0], "scratch0");
    scratch_[1] = act(sizes.scratch[1], "scratch1");
    maps_ = act(sizes.maps, "block_maps");
    depth_pooled_ = act(sizes.pooled, "depth_pooled");
    rgb_pooled_ = act(sizes.pooled, "rgb_pooled");
    static const int kChannels[6] = {0, 64, 128, 256, 512, 512};
    int h[6], w[6];  // pre-pool size of level k
    for (int k = 1; k <= 5; ++k) {
        h[k] = H >> (k - 1);
        w[k] = W >> (k - 1);
        offsets_[k] = act(int64_t(h[k] / 2) * (w[k] / 2) * kChannels[k] / 4, "pool" + std::to_string(k) + "_offsets");
    }
    winograd_ = blocks::winograd_scratch_for(g(), convs_, W, kChannels[5], bytes_);
    seq_ = std::make_unique<vk::CommandSequence>(g().ctx, g().pipelines);
    vk::CommandSequence& s = *seq_;
    s.begin();
    gpu::chw_to_tokens(s, in_depth_, 1, 4, tok_depth_);
    gpu::chw_to_tokens(s, in_rgb_, 3, 4, tok_rgb_);
    const gpu::GpuTensor *d_in = &tok_depth_, *y_in = &tok_rgb_;
    for (int k = 1; k <= 5; ++k) {
        stage_label_ = "encoder.block" + std::to_string(k);
        const int c = kChannels[k], ph = h[k] / 2, pw = w[k] / 2;
        block(s, encoder_block("DEPTH", k), *d_in, h[k], w[k], maps_, nullptr, nullptr, 0, 0, false);
        // The depth map is pooled before the RGB block's fusion overwrites it with the mean.
        if (k < 5) {
            const gpu::GpuTensor dk = gpu::view_as(maps_, {int64_t(h[k]) * w[k], c});
            const gpu::GpuTensor dp = gpu::view_as(depth_pooled_, {int64_t(ph) * pw, c});
            gpu::maxpool2d(s, {c, h[k], w[k], 2, 2, 0}, dk, dp);
        }
        block(s, encoder_block("RGB", k), *y_in, h[k], w[k], maps_, &maps_, nullptr, 0, 0, false);
        const gpu::GpuTensor f = gpu::view_as(maps_, {int64_t(h[k]) * w[k], c});
        const gpu::GpuTensor p = gpu::view_as(rgb_pooled_, {int64_t(ph) * pw, c});
        gpu::maxpool2x2_indices(s, f, c, h[k], w[k], p, offsets_[k]);
        d_in = &depth_pooled_;
        y_in = &rgb_pooled_;
        if (!profile_) s.mark(stage_label_);
    }
    // The decoder's block outputs go to `maps_` (the fused map is dead once pooled); each block's
    // first conv reads its input before a later conv writes there.
    const gpu::GpuTensor* y = &rgb_pooled_;
    for (int k = 5; k >= 1; --k) {
        stage_label_ = "decoder.block" + std::to_string(k);
        const gpu::GpuTensor& out = k == 1 ? logits_ : maps_;
        block(s, decoder_block(k, info_.num_classes), *y, h[k], w[k], out, nullptr, &offsets_[k], h[k] / 2, w[k] / 2,
              k == 1);
        y = &maps_;
        if (!profile_) s.mark(stage_label_);
    }
    s.end();
}

Tensor FuseNetGpu::forward(const Tensor& rgb, const Tensor& depth, ModelFeatures* features) {
    (void)features;  // intermediate maps are compared by offnet validate's per-conv rows
    info_.check_inputs(rgb, depth);
    require(rgb.shape[2] == height_ && rgb.shape[3] == width_,
            "FuseNet on the device was recorded for " + std::to_string(width_) + "x" + std::to_string(height_) +
                ", got input " + rgb.shape_str());
    gpu::upload_into(rgb, in_rgb_);
    gpu::upload_into(depth, in_depth_);
    seq_->submit_and_wait();
    const int64_t hw = int64_t(height_) * width_;
    const int l4 = blocks::round_up4(info_.num_classes);
    const Tensor tokens = gpu::download(gpu::view_as(logits_, {hw * l4}));
    Tensor logits({1, info_.num_classes, height_, width_});
    for (int c = 0; c < info_.num_classes; ++c)
        for (int64_t p = 0; p < hw; ++p) logits.data[c * hw + p] = tokens.data[p * l4 + c];
    return logits;
}

}  // namespace

std::unique_ptr<DeviceModel> make_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options) {
    return std::make_unique<FuseNetGpu>(engine, state, width, height, options);
}

}  // namespace offnet::fusenet
