// Vulkan forward pass of SNE-RoadSeg / RoadSeg. Every map is a token map [h*w, C] (channel
// fastest). Every conv runs in its form (blocks::choose_conv_form: a vec4 implicit GEMM or
// Winograd) with its BatchNorm folded in (blocks::fold_conv_batchnorm), and its epilogue does the
// rest of the layer: the Bottleneck's shortcut add and ReLU, and the stream fusion (+ the other
// stream after the ReLU), so no separate add or BatchNorm pass exists.
//
// Concatenations are channel slices of one buffer per decoder level L: level L holds
// [x_L_0 | x_L_1 | ... | x_L_n | slot] (n + 1 slots of C_L channels, the width of the level's
// widest concat). Node x_L_j = conv_block([x_L_0 .. x_L_{j-1} | up(x_{L+1}_{j-1})]) is
// computed by writing the upsample layer's output into slot j, running the block's first conv
// over the first j + 1 slots, and writing its second conv's output over slot j (the upsampled
// map is dead by then). The upsample layers never store the upsampled map: their conv reads
// the x2 align_corners interpolation as it reads its input (conv2d_upsample2's im2col,
// conv2d_winograd_upsample2's input transform). Outputs larger than one storage binding (the
// 288 MB level-1 buffer at 1280x704) are written in row chunks by the GEMM dispatcher. Scratch
// buffers are shared by liveness: the encoder's block buffers serve the decoder's intermediate
// conv.
#include <algorithm>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/conv_batchnorm.hpp"
#include "model/blocks/device_conv.hpp"
#include "model/blocks/recorded_model.hpp"
#include "model/net/engine_gpu.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"
#include "offnet/error.hpp"

namespace offnet::roadseg {
namespace {

// A channel slice of a token map: `channels` channels at `offset` of pixels `stride` apart.
struct Slice {
    const gpu::GpuTensor* t = nullptr;
    int stride = 0, offset = 0;
};

class RoadSegGpu : public blocks::RecordedDeviceModel {
public:
    RoadSegGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options);
    const ModelInfo& info() const override { return info_; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool fp16_storage() const override { return storage_ == gpu::Storage::F16; }
    Tensor forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features) override;

private:
    gpu::Gpu& g() { return engine_gpu(engine_); }
    gpu::GpuTensor act(int64_t floats, const std::string& name, bool f32 = false) {
        gpu::GpuTensor t = gpu::empty(g(), {floats}, name, f32 ? gpu::Storage::F32 : storage_);
        bytes_ += t.buffer->size();
        return t;
    }
    void upload_conv(const StateDict& state, const std::string& conv, const std::string& bn, blocks::ConvUse use);
    // Records conv `key` (stride, pad; kernel from its weight) from `in` (in_h x in_w stored
    // pixels; an upsample layer's conv sees 2 in_h x 2 in_w) into `out`.
    void conv(vk::CommandSequence& s, const std::string& key, Slice in, int in_h, int in_w, int stride, int pad,
              Slice out, const gpu::ConvEpilogue& epilogue);
    // One ResNet stage of one encoder; the last block writes `out` with post_add (the fusion).
    void stage(vk::CommandSequence& s, const std::string& encoder, int stage, Slice in, int in_h, int in_w, Slice out,
               const gpu::GpuTensor* post_add);
    void record();
    Tensor download_slice(const gpu::GpuTensor& t, int h, int w, int stride, int offset, int channels) const;

    Engine& engine_;
    ModelInfo info_;
    int width_, height_;
    bool profile_;
    gpu::Storage storage_ = gpu::Storage::F32;
    std::map<std::string, blocks::DeviceConv> convs_;
    gpu::GpuTensor in_rgb_, in_second_, tok_rgb_, tok_second_, out_tokens_;
    gpu::GpuTensor level_[6];  // level_[1..4]: concat buffers; level_[5]: x5_0
    gpu::GpuTensor stream_[2], pooled_, t1_, t2_, blk_[2], shortcut_;
    gpu::WinogradScratch winograd_;  // one chunk of a Winograd conv's tiles and products
    std::string stage_label_;        // label of the current stage (profile off: one timestamp each)
};

int level_stride(int level) {
    return level == 5 ? kLevelChannels[5] : kLevelChannels[level] * (kLevelNodes[level] + 1);
}

RoadSegGpu::RoadSegGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options)
    : engine_(engine), info_(model_info(state)), width_(width), height_(height), profile_(options.profile) {
    validate_state_dict(state, info_.kind == ModelKind::RoadSegDepth);
    info_.check_size(width, height);
    if (options.fp16_storage) {
        require(g().ctx.supports_uniform_texel_format(VK_FORMAT_R16G16B16A16_SFLOAT),
                "fp16 storage: device '" + engine.device().name + "' cannot read RGBA16F texel buffers");
        storage_ = gpu::Storage::F16;
    }
    for (const std::string enc : {"encoder_another_", "encoder_rgb_"}) {
        upload_conv(state, enc + "conv1", enc + "bn1", {2, 3});
        for (int st = 1; st <= 4; ++st)
            for (const Bottleneck& b : stage_blocks(enc, st)) {
                upload_conv(state, b.prefix + "conv1", b.prefix + "bn1", {1, 0});
                blocks::ConvUse use{b.stride, 1};
                use.winograd_allowed = encoder_winograd_allowed(st);
                upload_conv(state, b.prefix + "conv2", b.prefix + "bn2", use);
                upload_conv(state, b.prefix + "conv3", b.prefix + "bn3", {1, 0});
                if (b.downsample)
                    upload_conv(state, b.prefix + "downsample.0", b.prefix + "downsample.1", {b.stride, 0});
            }
    }
    blocks::ConvUse upsampled;  // the upsample layers' convs read their input x2 upsampled
    upsampled.input = blocks::LayerInput::Upsample2;
    for (const DecoderNode& n : decoder_nodes()) {
        upload_conv(state, n.conv() + ".conv1", n.conv() + ".bn1", {});
        upload_conv(state, n.conv() + ".conv2", n.conv() + ".bn2", {});
        upload_conv(state, n.up() + ".conv1", n.up() + ".bn1", upsampled);
    }
    upload_conv(state, "final.conv1", "final.bn1", upsampled);  // reads the upsampled level 1
    record();
}

void RoadSegGpu::upload_conv(const StateDict& state, const std::string& conv, const std::string& bn,
                             blocks::ConvUse use) {
    blocks::DeviceConv d =
        blocks::upload_conv(g(), blocks::fold_conv_batchnorm(state, conv, bn, kBatchNormEps), conv, storage_, use);
    bytes_ += d.weight_bytes();
    convs_[conv] = std::move(d);
}

void RoadSegGpu::conv(vk::CommandSequence& s, const std::string& key, Slice in, int in_h, int in_w, int stride, int pad,
                      Slice out, const gpu::ConvEpilogue& epilogue) {
    const blocks::DeviceConv& c = convs_.at(key);
    const bool upsample = c.input == blocks::LayerInput::Upsample2;
    gpu::Conv2dShape shape{c.cin, in_h, in_w, c.cout, c.kernel, c.kernel, stride, stride, pad, pad, 1};
    shape.input_hwc = shape.output_hwc = true;
    const gpu::ConvViews views{in.stride, in.offset, out.stride, out.offset};
    blocks::record_conv(s, c, shape, *in.t, *out.t, winograd_, views, epilogue);
    const int conv_h = upsample ? 2 * in_h : in_h, conv_w = upsample ? 2 * in_w : in_w;
    const int out_h = (conv_h + 2 * pad - c.kernel) / stride + 1, out_w = (conv_w + 2 * pad - c.kernel) / stride + 1;
    const double out_px = double(int64_t(out_h) * out_w);
    const std::string label = profile_ ? key : stage_label_;
    flops_[label] += 2.0 * out_px * c.real_cout * c.real_cin * c.kernel * c.kernel;
    executed_[label] += blocks::executed_conv_flops(c, out_h, out_w);
    // Each tensor read or written once: the input slice, the output slice, weights, epilogue inputs.
    traffic_[label] += double(in_h) * in_w * c.cin * in.t->element_bytes() + out_px * c.cout * out.t->element_bytes() +
                       c.weight_bytes() + (epilogue.residual ? epilogue.residual->bytes() : 0.0) +
                       (epilogue.post_add ? epilogue.post_add->bytes() : 0.0);
    if (profile_) s.mark(key);
}

void RoadSegGpu::stage(vk::CommandSequence& s, const std::string& encoder, int st, Slice in, int in_h, int in_w,
                       Slice out, const gpu::GpuTensor* post_add) {
    const std::vector<Bottleneck> blocks = stage_blocks(encoder, st);
    Slice cur = in;
    int h = in_h, w = in_w;
    gpu::GpuTensor t1, t2, sc, blk[2];
    for (size_t j = 0; j < blocks.size(); ++j) {
        const Bottleneck& b = blocks[j];
        const int oh = (h - 1) / b.stride + 1, ow = (w - 1) / b.stride + 1;
        const bool last = j + 1 == blocks.size();
        t1 = gpu::view_as(t1_, {int64_t(h) * w, b.planes});
        t2 = gpu::view_as(t2_, {int64_t(oh) * ow, b.planes});
        const gpu::GpuTensor* residual = cur.t;
        if (b.downsample) {
            sc = gpu::view_as(shortcut_, {int64_t(oh) * ow, b.out()});
            conv(s, b.prefix + "downsample.0", cur, h, w, b.stride, 0, {&sc}, {});
            residual = &sc;
        }
        conv(s, b.prefix + "conv1", cur, h, w, 1, 0, {&t1}, {nullptr, true});
        conv(s, b.prefix + "conv2", {&t1}, h, w, b.stride, 1, {&t2}, {nullptr, true});
        blk[j % 2] = gpu::view_as(blk_[j % 2], {int64_t(oh) * ow, b.out()});
        const Slice dest = last ? out : Slice{&blk[j % 2]};
        conv(s, b.prefix + "conv3", {&t2}, oh, ow, 1, 0, dest, {residual, true, last ? post_add : nullptr});
        cur = dest;
        h = oh;
        w = ow;
    }
}

void RoadSegGpu::record() {
    const int H = height_, W = width_;
    const int64_t HW = int64_t(H) * W;
    constexpr bool kF32 = true;  // inputs and logits stay float32 whatever the storage
    in_rgb_ = act(3 * HW, "rgb", kF32);
    in_rgb_ = gpu::view_as(in_rgb_, {1, 3, H, W});
    in_second_ = act(info_.second_channels * HW, "second", kF32);
    in_second_ = gpu::view_as(in_second_, {1, info_.second_channels, H, W});
    tok_rgb_ = act(4 * HW, "rgb_tokens", kF32);
    tok_second_ = act(4 * HW, "second_tokens", kF32);
    out_tokens_ = act(4 * HW, "logits_tokens", kF32);
    for (int level = 1; level <= 5; ++level)
        level_[level] = act((HW >> (2 * level)) * level_stride(level), "level" + std::to_string(level));
    // Scratch sizes (floats), the largest use of each at any size (see stage()).
    stream_[0] = act(16 * HW, "stream0");
    stream_[1] = act(16 * HW, "stream1");
    pooled_ = act(4 * HW, "pooled");
    t1_ = act(8 * HW, "block_t1");
    t2_ = act(4 * HW, "block_t2");
    blk_[0] = act(16 * HW, "block_out0");
    blk_[1] = act(16 * HW, "block_out1");
    shortcut_ = act(16 * HW, "shortcut");
    // A tile row of any level is at most that of a W-wide map of 512 channels: level L is W / 2^L
    // wide with at most (nodes + 1) kLevelChannels[L] <= 2^L 512 channels a conv.
    winograd_ = blocks::winograd_scratch_for(g(), convs_, W, 512, bytes_);

    seq_ = std::make_unique<vk::CommandSequence>(g().ctx, g().pipelines);
    vk::CommandSequence& s = *seq_;
    s.begin();
    const int h1 = H / 2, w1 = W / 2;
    // Stems: the fused sum x1_0 = relu(bn(conv(rgb))) + A goes straight into level 1's slot 0.
    stage_label_ = "stem";
    gpu::chw_to_tokens(s, in_second_, info_.second_channels, 4, tok_second_);
    gpu::chw_to_tokens(s, in_rgb_, 3, 4, tok_rgb_);
    gpu::GpuTensor a_stem = gpu::view_as(stream_[0], {int64_t(h1) * w1, 64});
    conv(s, "encoder_another_conv1", {&tok_second_}, H, W, 2, 3, {&a_stem}, {nullptr, true});
    conv(s, "encoder_rgb_conv1", {&tok_rgb_}, H, W, 2, 3, {&level_[1], level_stride(1), 0}, {nullptr, true, &a_stem});
    const int h2 = H / 4, w2 = W / 4;
    gpu::GpuTensor r_pool = gpu::view_as(pooled_, {int64_t(h2) * w2, 64});
    gpu::GpuTensor a_pool = gpu::view_as(stream_[1], {int64_t(h2) * w2, 64});
    gpu::maxpool2d(s, {64, h1, w1, 3, 2, 1, level_stride(1), 0}, level_[1], r_pool);
    gpu::maxpool2d(s, {64, h1, w1, 3, 2, 1, 0, 0}, a_stem, a_pool);
    if (!profile_) s.mark("stem");
    // Encoders, stage by stage: the other stream's stage first, then the RGB stream's, whose last
    // conv adds it (the fusion) and writes x_{s+1}_0 into slot 0 of level s + 1.
    gpu::GpuTensor a_cur = a_pool, a_next;
    Slice r_in{&r_pool};
    for (int st = 1; st <= 4; ++st) {
        stage_label_ = "encoder.layer" + std::to_string(st);
        const int in_h = H >> (st + (st == 1 ? 1 : 0)), in_w = W >> (st + (st == 1 ? 1 : 0));
        const int out_h = H >> (st + 1), out_w = W >> (st + 1);
        const int out_c = 4 * kStagePlanes[st - 1];
        a_next = gpu::view_as(stream_[st % 2 == 1 ? 0 : 1], {int64_t(out_h) * out_w, out_c});
        stage(s, "encoder_another_", st, {&a_cur}, in_h, in_w, {&a_next}, nullptr);
        const Slice r_out{&level_[st + 1], level_stride(st + 1), 0};
        stage(s, "encoder_rgb_", st, r_in, in_h, in_w, r_out, &a_next);
        r_in = r_out;
        a_cur = a_next;
        if (!profile_) s.mark(stage_label_);
    }
    // Decoder nodes in the published order.
    for (const DecoderNode& n : decoder_nodes()) {
        stage_label_ = "decoder." + n.name();
        const int L = n.level, c = kLevelChannels[L], hl = H >> L, wl = W >> L;
        const Slice src{&level_[L + 1], level_stride(L + 1), (n.index - 1) * kLevelChannels[L + 1]};
        const Slice slot{&level_[L], level_stride(L), n.index * c};
        conv(s, n.up() + ".conv1", src, H >> (L + 1), W >> (L + 1), 1, 1, slot, {nullptr, true});
        gpu::GpuTensor mid = gpu::view_as(blk_[0], {int64_t(hl) * wl, c});
        conv(s, n.conv() + ".conv1", {&level_[L], level_stride(L), 0}, hl, wl, 1, 1, {&mid}, {nullptr, true});
        conv(s, n.conv() + ".conv2", {&mid}, hl, wl, 1, 1, slot, {nullptr, true});
        if (!profile_) s.mark(stage_label_);
    }
    stage_label_ = "final";
    conv(s, "final.conv1", {&level_[1], level_stride(1), 4 * 64}, h1, w1, 1, 1, {&out_tokens_}, {nullptr, true});
    if (!profile_) s.mark("final");
    s.end();
}

Tensor RoadSegGpu::download_slice(const gpu::GpuTensor& t, int h, int w, int stride, int offset, int channels) const {
    const Tensor all = gpu::download(gpu::view_as(t, {int64_t(h) * w * stride}));
    Tensor out({1, channels, h, w});
    for (int64_t p = 0; p < int64_t(h) * w; ++p)
        for (int c = 0; c < channels; ++c) out.data[c * int64_t(h) * w + p] = all.data[p * stride + offset + c];
    return out;
}

Tensor RoadSegGpu::forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features) {
    info_.check_inputs(rgb, second);
    require(rgb.shape[2] == height_ && rgb.shape[3] == width_,
            info_.name + " on the device was recorded for " + std::to_string(width_) + "x" + std::to_string(height_) +
                ", got input " + rgb.shape_str());
    gpu::upload_into(rgb, in_rgb_);
    gpu::upload_into(second, in_second_);
    seq_->submit_and_wait();
    if (features) {
        for (int L = 1; L <= 5; ++L) {
            const int nodes = L == 5 ? 0 : kLevelNodes[L];
            for (int j = 0; j <= nodes; ++j)
                (*features)["x" + std::to_string(L) + "_" + std::to_string(j)] =
                    download_slice(level_[L], height_ >> L, width_ >> L, level_stride(L), j * kLevelChannels[L],
                                   kLevelChannels[L]);
        }
    }
    const Tensor tokens = gpu::download(out_tokens_);
    const int64_t hw = int64_t(height_) * width_;
    Tensor logits({1, info_.num_classes, height_, width_});
    for (int c = 0; c < info_.num_classes; ++c)
        for (int64_t p = 0; p < hw; ++p) logits.data[c * hw + p] = tokens.data[p * 4 + c];
    return logits;
}

}  // namespace

std::unique_ptr<DeviceModel> make_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options) {
    return std::make_unique<RoadSegGpu>(engine, state, width, height, options);
}

}  // namespace offnet::roadseg
