// Shared dispatch of the vec4 register-blocked GEMM (shaders/gemm_vec4.comp) used by linear,
// conv2d_gemm and conv2d_upsample2: block size per invocation, grid, texel bindings, and the
// split of a large output into row chunks that each fit one storage-buffer binding.
#pragma once
#include <string>

#include "host/gpu_tensor.hpp"
#include "params/gemm_vec4.h"

namespace offnet::gpu {

// The tensors of one GEMM. Absent bias / residual / post_add bind `a` again (never read: the
// shader's flags are specialization constants).
struct GemmOperands {
    const GpuTensor& a;
    const GpuTensor& wt;
    const GpuTensor* bias = nullptr;
    const GpuTensor* residual = nullptr;
    const GpuTensor* post_add = nullptr;
    const GpuTensor& y;
    const GpuTensor* unpool_offsets = nullptr;  // conv2d_vec4_unpool2 only: binding 6, read as R32UI
};

// p.M is the total number of output rows; p.a_stride4 / p.y_stride4 of 0 mean "dense" (K/4 or
// Cin/4 for A, N/4 for Y). Sets p.flags' bias/residual/post-add bits from the operands (a
// LINEAR_POST_HALF bit the caller set stays).
void dispatch_gemm_vec4(vk::CommandSequence& seq, const std::string& variant, params::GemmVec4Params p,
                        const GemmOperands& ops);

// The register block (rows x texel columns) the dispatcher picks for a GEMM of depth k, and the
// variant name it then dispatches (tests assert on it).
struct GemmBlock {
    uint32_t rows, col4;
};
GemmBlock gemm_block_for(const std::string& variant, uint32_t k, const KernelTuning& tuning, bool compact);
// subgroup_size: gemm_probe_subgroup_size() of the device (0: the subgroup-a probe is refused).
std::string gemm_variant_name(const std::string& variant, GemmBlock block, const KernelTuning& tuning,
                              uint32_t subgroup_size = 0);
// The subgroup size the subgroup-a probe is built for on this device, or 0 where it has none: the
// probe needs the size fixed at compile time, which lavapipe's is (its lane count: 4, 8 or 16);
// other drivers may vary it per pipeline.
uint32_t gemm_probe_subgroup_size(const DeviceInfo& device);

}  // namespace offnet::gpu
