#include "model/blocks/device_conv.hpp"

#include <algorithm>

#include "offnet/error.hpp"

namespace offnet::blocks {

const char* conv_form_name(ConvForm form) {
    switch (form) {
        case ConvForm::Winograd23: return "winograd23";
        case ConvForm::Winograd43: return "winograd43";
        default: return "implicit GEMM";
    }
}

namespace {

int out_tile(ConvForm form) { return form == ConvForm::Winograd43 ? 4 : 2; }

// The chunk of tile rows a Winograd conv takes at most, where one tile row is smaller.
constexpr int64_t kWinogradChunkBytes = int64_t(16) << 20;

}  // namespace

double DeviceConv::weight_bytes() const {
    double b = bias.bytes() + (weight.buffer ? weight.bytes() : 0.0);
    for (const gpu::GpuTensor& u : winograd) b += u.bytes();
    return b;
}

ConvForm choose_conv_form(const gpu::Conv2dShape& shape, const KernelTuning& tuning, const ConvUse& use) {
    const std::string& forced = tuning.conv3x3;
    require(forced.empty() || forced == "direct" || forced == "winograd23" || forced == "winograd43",
            "kernel tuning: conv3x3 form '" + forced + "' is unknown (expected direct, winograd23 or winograd43)");
    if (forced == "direct" || !gpu::conv2d_winograd_supported(shape)) return ConvForm::ImplicitGemm;
    if (forced == "winograd23") return ConvForm::Winograd23;
    if (forced == "winograd43") return ConvForm::Winograd43;
    // Measured on lavapipe (2-core Zen 5, 2026-12-24, docs/benchmarks.md), against the implicit
    // GEMM: F(4x4) 1.12x at 64 channels (where F(2x2) is 0.80x), 2.8x at 256 and 3.0x at 512;
    // F(2x2) 1.7-2.1x from 256. F(4x4) stores 36 values per 9 weights, F(2x2) 16: F(4x4) goes to
    // the convs whose weights are small (Cin Cout <= 2^15: at most 1.2 MB stored), F(2x2) up to
    // 512 x 512 (16.8 MB). Wider convs stay implicit GEMMs (SNE-RoadSeg's decoder convs of Cin >=
    // 1024, up to 75 MB of weights for a few thousand pixels), except where the input is upsampled
    // or unpooled: their implicit GEMM interpolates or unpools in its inner loop (33-40 GFLOP/s
    // against 50-70 for a stored input), so F(2x2) gains ~2.5x there, up to 2048 x 1024.
    // A classifier's few outputs (Cout < 16) stay implicit GEMMs: the transforms then cost more
    // than the GEMMs save (SNE-RoadSeg's final 64 -> 2 conv: 484 ms direct, 739 ms in F(4x4)).
    // Without F(4x4), F(2x2) from 128 input channels only.
    if (!use.winograd_allowed || shape.cout < 16) return ConvForm::ImplicitGemm;
    const int64_t weights = int64_t(shape.cin) * shape.cout;
    if (weights <= (int64_t(1) << 15) && use.f43_allowed) return ConvForm::Winograd43;
    if (!use.f43_allowed && shape.cin < 128) return ConvForm::ImplicitGemm;
    const int64_t widest = use.input == LayerInput::Plain ? int64_t(1) << 18 : int64_t(1) << 21;
    return weights <= widest ? ConvForm::Winograd23 : ConvForm::ImplicitGemm;
}

DeviceConv upload_conv(gpu::Gpu& g, const FoldedConv& f, const std::string& name, gpu::Storage storage, ConvUse use) {
    DeviceConv d;
    d.real_cout = static_cast<int>(f.weight.shape.at(0));
    d.real_cin = static_cast<int>(f.weight.shape.at(1));
    d.kernel = static_cast<int>(f.weight.shape.at(2));
    d.cout = round_up4(d.real_cout);
    d.cin = round_up4(d.real_cin);
    gpu::Conv2dShape shape{d.cin, 8, 8, d.cout, d.kernel, d.kernel, use.stride, use.stride, use.pad, use.pad, 1};
    shape.input_hwc = shape.output_hwc = true;
    d.form = choose_conv_form(shape, g.ctx.tuning(), use);
    d.input = use.input;
    const Tensor padded = pad_conv_channels(f.weight, d.cout, d.cin);
    if (d.form != ConvForm::ImplicitGemm) {
        // Float32 whatever the storage: rounding G w G^T to binary16 would add an error per weight
        // that the direct form's rounding of w does not have.
        d.winograd = gpu::upload_winograd_weight(g, padded, out_tile(d.form), name + ".winograd");
    } else {
        d.weight = gpu::upload(g, gpu::conv2d_gemm_weight_layout(padded), name + ".weight", storage);
    }
    d.bias = gpu::upload(g, pad_vector(f.bias, d.cout), name + ".bias", storage);
    return d;
}

double executed_conv_flops(const DeviceConv& c, int out_h, int out_w) {
    const double channels = double(c.cin) * c.cout;
    if (c.form == ConvForm::ImplicitGemm) return 2.0 * out_h * out_w * channels * c.kernel * c.kernel;
    const int m = out_tile(c.form), n = m + 2;
    const int tile_rows = (out_h + m - 1) / m, tile_cols = (out_w + m - 1) / m;  // partial tiles cost whole ones
    const double tiles = double(tile_rows) * tile_cols;
    return 2.0 * tiles * n * n * channels;
}

gpu::WinogradScratch winograd_scratch(gpu::Gpu& g, int width, int channels) {
    gpu::Conv2dShape widest{round_up4(channels), 4, width, round_up4(channels), 3, 3, 1, 1, 1, 1, 1};
    const int64_t one_row =
        std::max(gpu::winograd_scratch_floats(widest, 2, 0), gpu::winograd_scratch_floats(widest, 4, 0));
    const int64_t floats = std::max<int64_t>(one_row, kWinogradChunkBytes / 4);
    return {gpu::empty(g, {floats}, "winograd_tiles"), gpu::empty(g, {floats}, "winograd_products")};
}

void record_conv(vk::CommandSequence& seq, const DeviceConv& c, const gpu::Conv2dShape& shape, const gpu::GpuTensor& x,
                 const gpu::GpuTensor& y, const gpu::WinogradScratch& scratch, const gpu::ConvViews& views,
                 const gpu::ConvEpilogue& epilogue, const ConvSource& source) {
    const bool winograd = c.form != ConvForm::ImplicitGemm;
    require((source.offsets != nullptr) == (c.input == LayerInput::Unpool2),
            "record_conv: window offsets are for a conv uploaded to read an unpooled input, and it needs them");
    switch (c.input) {
        case LayerInput::Upsample2:
            if (winograd)
                gpu::conv2d_winograd_upsample2(seq, shape, x, c.winograd, c.bias, y, scratch, views, epilogue);
            else
                gpu::conv2d_upsample2(seq, shape, x, c.weight, c.bias, y, views, epilogue);
            return;
        case LayerInput::Unpool2:
            // A failure on demand, for the tests that one network's error costs only its own rows.
            require(seq.tuning().perturb != "unpool-error",
                    std::string(winograd ? "conv2d_winograd_unpool2" : "conv2d_unpool2") +
                        ": failed on purpose (kernel tuning perturb = \"unpool-error\", a test of error paths)");
            if (winograd)
                gpu::conv2d_winograd_unpool2(seq, shape, source.pooled_h, source.pooled_w, x, *source.offsets,
                                             c.winograd, c.bias, y, scratch, views, epilogue);
            else
                gpu::conv2d_unpool2(seq, shape, source.pooled_h, source.pooled_w, x, *source.offsets, c.weight, c.bias,
                                    y, views, epilogue);
            return;
        default:
            if (winograd)
                gpu::conv2d_winograd(seq, shape, x, c.winograd, c.bias, y, scratch, views, epilogue);
            else
                gpu::conv2d_gemm(seq, shape, x, c.weight, c.bias, y, views, epilogue);
    }
}

}  // namespace offnet::blocks
