// offnet validate for SNE-RoadSeg: one row per conv layer (its real weights, a seeded random input
// of its real shape): the device's folded conv (BatchNorm in the weights, residual and ReLU in the
// epilogue, upsampling in the im2col) against the CPU reference's literal upsample -> conv ->
// BatchNorm -> (+ shortcut) -> ReLU; then the whole network's logits.
#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/conv_batchnorm.hpp"
#include "model/ref/ref_ops.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"
#include "offnet/validation.hpp"

namespace offnet::roadseg {

namespace {
int round4(int c) { return (c + 3) / 4 * 4; }
}  // namespace

std::vector<ValidationRow> validate_layers(Engine& engine, const StateDict& state, int width, int height) {
    gpu::Gpu& g = engine.gpu();
    std::vector<ValidationRow> rows;
    uint32_t seed = 1;
    for (const ConvLayer& l : conv_layers(width, height)) {
        const Tensor& w = state.tensors.at(l.conv + ".weight");
        const int cout = static_cast<int>(w.shape[0]), cin = static_cast<int>(w.shape[1]);
        const int k = static_cast<int>(w.shape[2]);
        const int conv_h = l.upsample ? 2 * l.in_h : l.in_h, conv_w = l.upsample ? 2 * l.in_w : l.in_w;
        const int oh = (conv_h + 2 * l.pad - k) / l.stride + 1, ow = (conv_w + 2 * l.pad - k) / l.stride + 1;
        const Tensor x = random_tensor({1, cin, l.in_h, l.in_w}, seed++, -1.0f, 1.0f);
        const Tensor shortcut = random_tensor({1, cout, oh, ow}, seed++, -1.0f, 1.0f);
        // CPU: literal.
        const Tensor* bias = state.tensors.count(l.conv + ".bias") ? &state.tensors.at(l.conv + ".bias") : nullptr;
        const Tensor in = l.upsample ? ref::resize_bilinear_align_corners(x, conv_h, conv_w) : x;
        Tensor want = ref::conv2d_im2col(in, w, bias, {l.stride, l.stride, l.pad, l.pad, 1});
        auto bn = [&](const char* s) -> const Tensor& { return state.tensors.at(l.bn + "." + s); };
        want = ref::batchnorm(want, bn("weight"), bn("bias"), bn("running_mean"), bn("running_var"), kBatchNormEps);
        if (l.residual) want = ref::add(want, shortcut);
        if (l.relu) want = ref::relu(want);
        // Device: folded, channels padded to multiples of 4 (as the network runs it).
        const blocks::FoldedConv f = blocks::fold_conv_batchnorm(state, l.conv, l.bn, kBatchNormEps);
        const int cin4 = round4(cin), cout4 = round4(cout);
        const Tensor x_tokens = ref::chw_to_tokens(ref::concat_channels({&x}));
        Tensor padded_x({int64_t(l.in_h) * l.in_w, cin4});
        for (int64_t p = 0; p < int64_t(l.in_h) * l.in_w; ++p)
            for (int c = 0; c < cin; ++c) padded_x.data[p * cin4 + c] = x_tokens.data[p * cin + c];
        Tensor padded_sc({int64_t(oh) * ow, cout4});
        const Tensor sc_tokens = ref::chw_to_tokens(shortcut);
        for (int64_t p = 0; p < int64_t(oh) * ow; ++p)
            for (int c = 0; c < cout; ++c) padded_sc.data[p * cout4 + c] = sc_tokens.data[p * cout + c];
        auto gx = gpu::upload(g, padded_x, "validate.x");
        auto gw = gpu::upload(g, ref::conv_weight_to_gemm(blocks::pad_conv_channels(f.weight, cout4, cin4)), "validate.w");
        auto gb = gpu::upload(g, blocks::pad_vector(f.bias, cout4), "validate.b");
        auto gsc = gpu::upload(g, padded_sc, "validate.shortcut");
        auto gy = gpu::empty(g, {int64_t(oh) * ow, cout4}, "validate.y");
        gpu::Conv2dShape shape{cin4, l.in_h, l.in_w, cout4, k, k, l.stride, l.stride, l.pad, l.pad, 1};
        shape.input_hwc = shape.output_hwc = true;
        const gpu::ConvEpilogue epilogue{l.residual ? &gsc : nullptr, l.relu, nullptr};
        gpu::run_now(g, [&](vk::CommandSequence& s) {
            if (l.upsample)
                gpu::conv2d_upsample2(s, shape, gx, gw, gb, gy, {}, epilogue);
            else
                gpu::conv2d_gemm(s, shape, gx, gw, gb, gy, {}, epilogue);
        });
        const Tensor y = gpu::download(gy);
        Tensor got({1, cout, oh, ow});
        for (int64_t p = 0; p < int64_t(oh) * ow; ++p)
            for (int c = 0; c < cout; ++c) got.data[c * int64_t(oh) * ow + p] = y.data[p * cout4 + c];
        // fp32 sums of up to 9 * 2048 terms in another order, BatchNorm folded into the weights
        // (one extra rounding each): 1e-4 abs-or-rel, 1e-3 where K > 4608 (measured <= 3e-5).
        const double tol = int64_t(cin) * k * k > 4608 ? 1e-3 : 1e-4;
        rows.push_back(compare_tensors(l.conv + (l.upsample ? " (upsample, " : " (") + "+" + l.bn + ")", got, want, tol,
                                       tol, 1e-9));
    }
    const ModelInfo info = model_info(state);
    const Tensor rgb = random_tensor({1, 3, height, width}, 101, 0.0f, 1.0f);
    const Tensor second = info.second_input == SecondInput::Depth ? random_tensor({1, 1, height, width}, 102, 0.0f, 0.3f)
                                                                  : random_tensor({1, 3, height, width}, 102, -1.0f, 1.0f);
    const Tensor got = make_device_model(engine, state, width, height, {})->forward(rgb, second);
    const Tensor want = make_cpu_model(state)->forward(rgb, second);
    // The PyTorch parity bar of tests/test_sne_roadseg.cpp.
    rows.push_back(compare_tensors("network.logits", got, want, 1e-3, 0, 1e-8));
    return rows;
}

}  // namespace offnet::roadseg
