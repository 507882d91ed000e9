// A (BatchNorm-folded) conv in the device layout of the vec4 implicit GEMM: channels padded to
// multiples of 4 with zeros (a 3-channel image enters as 4, a 2-class output leaves as 4), the
// weight reordered to [(ky, kx, ci), Cout4], or for a Winograd form its 16 or 36 transformed matrices.
// Used by the CNNs' forward passes and their validate rows.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/conv_batchnorm.hpp"

namespace offnet::blocks {

inline int round_up4(int c) { return (c + 3) / 4 * 4; }

// How a conv runs on the device (KernelTuning::conv3x3 forces one).
enum class ConvForm { ImplicitGemm, Winograd23, Winograd43 };
const char* conv_form_name(ConvForm form);

// What a conv reads: its stored input, or that input x2 upsampled (bilinear, align_corners) or
// max-unpooled, computed as the conv reads it (the transformed map is never stored).
enum class LayerInput { Plain, Upsample2, Unpool2 };

struct DeviceConv {
    ConvForm form = ConvForm::ImplicitGemm;
    gpu::GpuTensor weight, bias;           // [(ky, kx, ci), Cout4] (implicit GEMM only), [Cout4]
    std::vector<gpu::GpuTensor> winograd;  // Winograd: the 16 or 36 matrices [Cin4, Cout4] (float32)
    int cin = 0, cout = 0;                 // padded to multiples of 4
    int real_cin = 0, real_cout = 0, kernel = 1;
    LayerInput input = LayerInput::Plain;  // what it reads (ConvUse::input at upload; record_conv runs it so)
    double weight_bytes() const;           // as stored: the weight in its form, and the bias
};

// How a network runs a conv, which decides the form it may take: Winograd needs stride 1 and
// padding 1 (the input may be stored, upsampled or unpooled: every form reads all three).
struct ConvUse {
    int stride = 1, pad = 1;
    LayerInput input = LayerInput::Plain;  // see choose_conv_form
    bool f43_allowed = true;               // see choose_conv_form
    bool winograd_allowed = true;          // false: the implicit GEMM (memory the network spends better)
};
// The form of a conv of `shape` run as `use` on a device with `tuning`: where Winograd applies,
// the form that `offnet bench --ops --op conv3x3` measured fastest for its channels (see the
// .cpp), else the implicit GEMM. `use.f43_allowed` false: never F(4x4, 3x3) unless forced (a
// network whose max-unpooling turns its larger rounding into moved values); `winograd_allowed`
// false: the implicit GEMM unless forced. Unknown KernelTuning::conv3x3 values are an
// InvalidArgument.
ConvForm choose_conv_form(const gpu::Conv2dShape& shape, const KernelTuning& tuning, const ConvUse& use = {});
DeviceConv upload_conv(gpu::Gpu& g, const FoldedConv& conv, const std::string& name,
                       gpu::Storage storage = gpu::Storage::F32, ConvUse use = {});

// The FLOPs conv `c` executes for an out_h x out_w output in its form, on its padded channels:
// the implicit GEMM's 2 Cin Cout k^2 per pixel, or for F(m x m, 3x3) the GEMMs' 2 Cin Cout (m + 2)^2
// per m x m tile (the transforms' adds not counted).
double executed_conv_flops(const DeviceConv& c, int out_h, int out_w);

// Scratch for the Winograd convs of a network `width` pixels wide with at most `channels`
// channels a map: one tile row of any layer, or chunks of 16 MiB where that is larger.
gpu::WinogradScratch winograd_scratch(gpu::Gpu& g, int width, int channels);

// The unpooling's offsets and pooled size, for a conv uploaded to read LayerInput::Unpool2.
struct ConvSource {
    int pooled_h = 0, pooled_w = 0;           // Unpool2: the stored (pooled) size
    const gpu::GpuTensor* offsets = nullptr;  // Unpool2: maxpool2x2_indices' window offsets
};

// Records conv `c` of `x` into `y` in its form, reading its input as it was uploaded to
// (DeviceConv::input; `source` only for Unpool2). The shape's channels are c's padded ones; its
// size is as conv2d_upsample2 and conv2d_unpool2 take it: the stored input's for Upsample2, the
// unpooled one for Unpool2.
void record_conv(vk::CommandSequence& seq, const DeviceConv& c, const gpu::Conv2dShape& shape, const gpu::GpuTensor& x,
                 const gpu::GpuTensor& y, const gpu::WinogradScratch& scratch, const gpu::ConvViews& views,
                 const gpu::ConvEpilogue& epilogue, const ConvSource& source = {});

}  // namespace offnet::blocks
