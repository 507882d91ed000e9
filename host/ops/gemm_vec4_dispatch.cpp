#include "host/ops/gemm_vec4_dispatch.hpp"

#include <cstdio>
#include <cstdlib>

namespace offnet::gpu {

void dispatch_gemm_vec4(vk::CommandSequence& seq, const std::string& variant, const params::GemmVec4Params& p,
                        const GpuTensor& a, const GpuTensor& wt, const GpuTensor& bias, const GpuTensor& residual,
                        const GpuTensor& y) {
    // Register block of Y per invocation: 8 rows x 8 columns measured fastest on lavapipe over
    // the network's shapes (22-39 GFLOP/s; 16x8 or 8x16 spill registers and run 4x slower).
    // Tuning knob for benchmarks: OFFNET_LINEAR_BLOCK=ROWSxCOL4.
    uint32_t rows = 8, col4 = 2;
    if (const char* env = std::getenv("OFFNET_LINEAR_BLOCK")) {
        unsigned r = 0, c = 0;
        if (std::sscanf(env, "%ux%u", &r, &c) == 2 && r >= 1 && r <= 32 && c >= 1 && c <= 8) {
            rows = r;
            col4 = c;
        }
    }
    // OFFNET_PERTURB=linear swaps in a deliberately wrong linear (tests of offnet validate).
    std::string shader = variant;
    if (const char* perturb = std::getenv("OFFNET_PERTURB"))
        if (variant == "gemm_vec4" && std::string(perturb) == "linear") shader = "gemm_vec4_perturbed";
    vk::PipelineDesc desc{shader,
                          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                          sizeof(p),
                          {rows, col4}};
    const uint64_t blocks = uint64_t((p.N / 4 + col4 - 1) / col4) * uint64_t((p.M + rows - 1) / rows);
    Grid g = grid_for(blocks, 64);
    seq.dispatch(desc, {a.read(), wt.read(), bias.read(), residual.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
