// A (BatchNorm-folded) conv in the device layout of the vec4 implicit GEMM: channels padded to
// multiples of 4 with zeros (a 3-channel image enters as 4, a 2-class output leaves as 4), the
// weight reordered to [(ky, kx, ci), Cout4]. Used by the CNNs' forward passes and their validate rows.
#pragma once
#include <string>

#include "host/gpu_tensor.hpp"
#include "model/blocks/conv_batchnorm.hpp"

namespace offnet::blocks {

inline int round_up4(int c) { return (c + 3) / 4 * 4; }

struct DeviceConv {
    gpu::GpuTensor weight, bias;  // [(ky, kx, ci), Cout4], [Cout4]
    int cin = 0, cout = 0;        // padded to multiples of 4
    int real_cin = 0, real_cout = 0, kernel = 1;
};

DeviceConv upload_conv(gpu::Gpu& g, const FoldedConv& conv, const std::string& name,
                       gpu::Storage storage = gpu::Storage::F32);

}  // namespace offnet::blocks
