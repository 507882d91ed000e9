#include "host/ops/gemm_vec4_dispatch.hpp"

#include <cstdio>
#include <cstdlib>

namespace offnet::gpu {

void dispatch_gemm_vec4(vk::CommandSequence& seq, const std::string& variant, const params::GemmVec4Params& p,
                        const GpuTensor& a, const GpuTensor& wt, const GpuTensor& bias, const GpuTensor& residual,
                        const GpuTensor& y) {
    // Register block of Y per invocation (named accumulators, shaders/include/register_block.glsl),
    // measured on lavapipe with `offnet bench --ops` (LP_NATIVE_VECTOR_WIDTH=512, same run):
    // 16 rows x 4 texels is best or level on the network's K < 1024 shapes (stage-4 fc1
    // 512->2048: 39 GFLOP/s vs 20 for 8x4; patch_embed1 20 vs 18), 16 x 2 on K >= 1024 (the
    // 2048x1024x1024 reference: 48 vs 42). Tuning knob for benchmarks: OFFNET_LINEAR_BLOCK=ROWSxCOL4
    // (a block shaders/variants.txt builds).
    uint32_t rows = 16, col4 = p.K >= 1024 ? 2 : 4;
    if (const char* env = std::getenv("OFFNET_LINEAR_BLOCK")) {
        unsigned r = 0, c = 0;
        if (std::sscanf(env, "%ux%u", &r, &c) == 2) {
            rows = r;
            col4 = c;
        }
    }
    // OFFNET_PERTURB=linear swaps in a deliberately wrong linear (tests of offnet validate),
    // built with the shader's default block of 8 x 2.
    const char* perturb = std::getenv("OFFNET_PERTURB");
    const bool perturbed = variant == "gemm_vec4" && perturb && std::string(perturb) == "linear";
    if (perturbed) rows = 8, col4 = 2;
    // Variant names: the default block (8 x 2) is the plain name, others get _r<R>c<C>.
    std::string shader = perturbed ? "gemm_vec4_perturbed" : variant;
    if (!perturbed && (rows != 8 || col4 != 2)) shader += "_r" + std::to_string(rows) + "c" + std::to_string(col4);
    shader = variant_for_output(shader, y);
    vk::PipelineDesc desc{shader,
                          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                          sizeof(p),
                          {p.flags}};
    const uint64_t blocks = uint64_t((p.N / 4 + col4 - 1) / col4) * uint64_t((p.M + rows - 1) / rows);
    Grid g = grid_for(blocks, 64);
    seq.dispatch(desc, {a.read(), wt.read(), bias.read(), residual.read(), y.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
