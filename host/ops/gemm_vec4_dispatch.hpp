// Shared dispatch of the vec4 register-blocked GEMM (shaders/gemm_vec4.comp) used by linear and
// conv2d_gemm: block size per invocation, grid, texel bindings.
#pragma once
#include <string>

#include "host/gpu_tensor.hpp"
#include "params/gemm_vec4.h"

namespace offnet::gpu {

void dispatch_gemm_vec4(vk::CommandSequence& seq, const std::string& variant, const params::GemmVec4Params& p,
                        const GpuTensor& a, const GpuTensor& wt, const GpuTensor& bias, const GpuTensor& residual,
                        const GpuTensor& y);

}  // namespace offnet::gpu
