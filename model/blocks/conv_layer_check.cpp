#include "model/blocks/conv_layer_check.hpp"
#include "model/net/engine_gpu.hpp"
#include "model/net/timed_run.hpp"
#include "model/net/validation_row.hpp"

#include <algorithm>
#include <cstring>
#include <random>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/conv_batchnorm.hpp"
#include "model/blocks/device_conv.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::blocks {
namespace {

// [1, C, h, w] -> tokens [h*w, c4] with the channels past C zero.
Tensor padded_tokens(const Tensor& x, int c4) {
    const int64_t c = x.dim(1), px = x.dim(2) * x.dim(3);
    const Tensor t = ref::chw_to_tokens(x);
    Tensor out({px, c4});
    for (int64_t p = 0; p < px; ++p)
        for (int64_t j = 0; j < c; ++j) out.data[p * c4 + j] = t.data[p * c + j];
    return out;
}

}  // namespace

int ConvLayerCheck::seen_h() const {
    return use.input == LayerInput::Upsample2 ? 2 * in_h : use.input == LayerInput::Unpool2 ? conv_h : in_h;
}

int ConvLayerCheck::seen_w() const {
    return use.input == LayerInput::Upsample2 ? 2 * in_w : use.input == LayerInput::Unpool2 ? conv_w : in_w;
}

ValidationRow check_conv_layer(Engine& engine, const StateDict& state, const ConvLayerCheck& l, uint32_t seed,
                               int timing_repeats) {
    gpu::Gpu& g = engine_gpu(engine);
    const ConvUse& use = l.use;
    const Tensor& w = state.tensors.at(l.conv + ".weight");
    const int cout = static_cast<int>(w.shape[0]), cin = static_cast<int>(w.shape[1]), k = static_cast<int>(w.shape[2]);
    const int conv_h = l.seen_h(), conv_w = l.seen_w();
    const int oh = (conv_h + 2 * use.pad - k) / use.stride + 1, ow = (conv_w + 2 * use.pad - k) / use.stride + 1;
    const Tensor x = random_tensor({1, cin, l.in_h, l.in_w}, seed, -1.0f, 1.0f);
    const Tensor shortcut = random_tensor({1, cout, oh, ow}, seed + 1, -1.0f, 1.0f);
    const Tensor fused_with = random_tensor({1, cout, oh, ow}, seed + 3, -1.0f, 1.0f);
    // Unpooling: a random window offset per pooled element.
    Tensor offsets({1, cin, l.in_h, l.in_w});
    std::mt19937 rng(seed + 2);
    for (auto& v : offsets.data) v = static_cast<float>(rng() % 4);
    // CPU: literal.
    const Tensor* bias = state.tensors.count(l.conv + ".bias") ? &state.tensors.at(l.conv + ".bias") : nullptr;
    const Tensor in = use.input == LayerInput::Upsample2 ? ref::resize_bilinear_align_corners(x, conv_h, conv_w)
                      : use.input == LayerInput::Unpool2 ? ref::maxunpool2x2(x, offsets, conv_h, conv_w)
                                                         : x;
    Tensor want = ref::conv2d_im2col(in, w, bias, {use.stride, use.stride, use.pad, use.pad, 1});
    if (!l.bn.empty()) {
        auto bn = [&](const char* s) -> const Tensor& { return state.tensors.at(l.bn + "." + s); };
        want = ref::batchnorm(want, bn("weight"), bn("bias"), bn("running_mean"), bn("running_var"), l.eps);
    }
    if (l.residual) want = ref::add(want, shortcut);
    if (l.relu) want = ref::relu(want);
    if (l.post_add) want = ref::add(want, fused_with);
    if (l.post_mean)
        for (float& v : want.data) v *= 0.5f;
    // Device: folded, channels padded to multiples of 4 (as the networks run it).
    const FoldedConv f = l.bn.empty() ? FoldedConv{w, *bias} : fold_conv_batchnorm(state, l.conv, l.bn, l.eps);
    const DeviceConv dc = upload_conv(g, f, "validate." + l.conv, gpu::Storage::F32, use);
    const int cin4 = dc.cin, cout4 = dc.cout;
    auto gx = gpu::upload(g, padded_tokens(x, cin4), "validate.x");
    auto gsc = gpu::upload(g, padded_tokens(shortcut, cout4), "validate.shortcut");
    auto gfused = gpu::upload(g, padded_tokens(fused_with, cout4), "validate.fused_with");
    auto gy = gpu::empty(g, {int64_t(oh) * ow, cout4}, "validate.y");
    // Offsets packed as maxpool2x2_indices writes them: 4 channels' 2-bit offsets per uint.
    Tensor packed({int64_t(l.in_h) * l.in_w * cin4 / 4});
    for (int64_t p = 0; p < int64_t(l.in_h) * l.in_w; ++p)
        for (int c = 0; c < cin; ++c) {
            uint32_t bits;
            std::memcpy(&bits, &packed.data[p * cin4 / 4 + c / 4], 4);
            bits |= uint32_t(offsets.data[int64_t(c) * l.in_h * l.in_w + p]) << (2 * (c % 4));
            std::memcpy(&packed.data[p * cin4 / 4 + c / 4], &bits, 4);
        }
    auto goff = gpu::upload(g, packed, "validate.offsets");
    // The size record_conv takes: the stored input's, or for unpooling the unpooled one.
    const bool unpool = use.input == LayerInput::Unpool2;
    gpu::Conv2dShape shape{
        cin4, unpool ? conv_h : l.in_h, unpool ? conv_w : l.in_w, cout4, k, k, use.stride, use.stride, use.pad, use.pad,
        1};
    shape.input_hwc = shape.output_hwc = true;
    const gpu::ConvEpilogue epilogue{l.residual ? &gsc : nullptr, l.relu, l.post_add ? &gfused : nullptr, l.post_mean};
    const gpu::WinogradScratch winograd =
        dc.form != ConvForm::ImplicitGemm ? winograd_scratch(g, conv_w, std::max(cin4, cout4)) : gpu::WinogradScratch{};
    const ConvSource source{l.in_h, l.in_w, unpool ? &goff : nullptr};
    const TimedRun timing = run_timed(g, timing_repeats, [&](vk::CommandSequence& s) {
        record_conv(s, dc, shape, gx, gy, winograd, {}, epilogue, source);
    });
    const Tensor y = gpu::download(gy);
    Tensor got({1, cout, oh, ow});
    for (int64_t p = 0; p < int64_t(oh) * ow; ++p)
        for (int c = 0; c < cout; ++c) got.data[c * int64_t(oh) * ow + p] = y.data[p * cout4 + c];
    // Winograd layers take their op's bar where it is wider (F(4x4)'s transforms amplify rounding).
    const check::Tolerance& tol = int64_t(cin) * k * k > 4608       ? tolerances::kCnnConvLayerLong
                                  : dc.form == ConvForm::Winograd43 ? tolerances::kWinograd43
                                  : dc.form == ConvForm::Winograd23 ? tolerances::kWinograd23
                                                                    : tolerances::kCnnConvLayer;
    const std::string form = dc.form != ConvForm::ImplicitGemm ? std::string(conv_form_name(dc.form)) + ", " : "";
    const std::string what = use.input == LayerInput::Upsample2 ? " (upsample, " + form
                             : use.input == LayerInput::Unpool2 ? " (unpool, " + form
                                                                : " (" + form;
    const std::string fusion = l.post_mean ? ", mean fusion" : l.post_add ? ", add fusion" : "";
    return timed_row(validation_row(l.conv + what + (l.bn.empty() ? std::string("no BN") : "+" + l.bn) + fusion + ")",
                                    got, want, tol),
                     timing);
}

}  // namespace offnet::blocks
