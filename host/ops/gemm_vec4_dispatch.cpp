#include "host/ops/gemm_vec4_dispatch.hpp"

#include <algorithm>

#include "offnet/error.hpp"
#include "params/linear.h"

namespace offnet::gpu {

GemmBlock gemm_block_for(const std::string& variant, uint32_t k, const KernelTuning& tuning) {
    // Register block of Y per invocation (named accumulators, shaders/include/register_block.glsl),
    // measured on lavapipe with `offnet bench --ops` (LP_NATIVE_VECTOR_WIDTH=512, same run):
    // 16 rows x 4 texels is best or level on the network's K < 1024 shapes (stage-4 fc1
    // 512->2048: 39 GFLOP/s vs 20 for 8x4; patch_embed1 20 vs 18), 16 x 2 on K >= 1024 (the
    // 2048x1024x1024 reference: 48 vs 42). KernelTuning::gemm_block_* forces another (a block
    // shaders/variants.txt builds) for benchmarks and tests.
    GemmBlock b{16, k >= 1024 ? 2u : 4u};
    // The interpolating (up2) and unpooling im2cols cost several fetches per A texel: 16 x 4
    // blocks spread that over twice the columns. Measured on SNE-RoadSeg's upsample layers at
    // 640x352 (same run): 20-21 -> 24-30 GFLOP/s.
    if (variant.rfind("conv2d_vec4_up2", 0) == 0 || variant.rfind("conv2d_vec4_unpool2", 0) == 0) b = {16, 4};
    if (tuning.gemm_block_rows != 0 || tuning.gemm_block_col4 != 0) {
        require(tuning.gemm_block_rows != 0 && tuning.gemm_block_col4 != 0,
                "kernel tuning: a GEMM block needs both rows and vec4 columns");
        b = {tuning.gemm_block_rows, tuning.gemm_block_col4};
    }
    // perturb = "linear" swaps in a deliberately wrong linear (tests of offnet validate), built
    // with the shader's default block of 8 x 2.
    if (variant == "gemm_vec4" && tuning.perturb == "linear") b = {8, 2};
    return b;
}

std::string gemm_variant_name(const std::string& variant, GemmBlock b, const KernelTuning& tuning) {
    if (variant == "gemm_vec4" && tuning.perturb == "linear") return "gemm_vec4_perturbed";
    // Variant names: the default block (8 x 2) is the plain name, others get _r<R>c<C>.
    if (b.rows == 8 && b.col4 == 2) return variant;
    return variant + "_r" + std::to_string(b.rows) + "c" + std::to_string(b.col4);
}

void dispatch_gemm_vec4(vk::CommandSequence& seq, const std::string& variant, params::GemmVec4Params p,
                        const GemmOperands& ops) {
    const bool im2col = variant.rfind("conv2d_vec4", 0) == 0;
    if (p.a_stride4 == 0) p.a_stride4 = im2col ? p.cin / 4 : p.K / 4;
    if (p.y_stride4 == 0) p.y_stride4 = p.N / 4;
    p.flags &= ~(LINEAR_HAS_BIAS | LINEAR_HAS_RESIDUAL | LINEAR_POST_ADD);
    if (ops.bias) p.flags |= LINEAR_HAS_BIAS;
    if (ops.residual) p.flags |= LINEAR_HAS_RESIDUAL;
    if (ops.post_add) p.flags |= LINEAR_POST_ADD;
    const uint64_t total_rows = p.M;
    require(total_rows >= 1, variant + ": empty output");
    require(p.y_offset4 + p.N / 4 <= p.y_stride4, variant + ": output columns overrun the output row stride");
    require((total_rows - 1) * p.y_stride4 + p.y_stride4 <= uint64_t(ops.y.numel()) / 4,
            variant + ": output tensor " + shape_to_string(ops.y.shape) + " is smaller than its view");
    for (const GpuTensor* t : {&ops.a, &ops.wt, ops.bias, ops.residual, ops.post_add, ops.unpool_offsets}) {
        if (!t) continue;
        const uint64_t texels = t == ops.unpool_offsets ? uint64_t(t->numel()) : uint64_t(t->numel()) / 4;
        require(texels <= seq.context().properties().limits.maxTexelBufferElements,
                variant + ": input " + shape_to_string(t->shape) + " has " + std::to_string(texels) +
                    " texels, more than this device's maxTexelBufferElements (" +
                    std::to_string(seq.context().properties().limits.maxTexelBufferElements) + ")");
    }
    const GemmBlock block = gemm_block_for(variant, p.K, seq.tuning());
    const std::string shader = variant_for_output(gemm_variant_name(variant, block, seq.tuning()), ops.y);
    const bool unpool = variant.rfind("conv2d_vec4_unpool2", 0) == 0;
    require(unpool == (ops.unpool_offsets != nullptr), variant + ": unpool offsets go with the unpool variant only");
    std::vector<VkDescriptorType> types = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER};
    if (unpool) types.push_back(VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER);
    vk::PipelineDesc desc{shader, types, sizeof(p), {p.flags}};
    // Output rows per dispatch: as many as one storage binding holds, a multiple of 64 rows so
    // every chunk's byte offset is a multiple of 64 * 16 bytes (>= any minStorageBufferOffsetAlignment).
    const uint64_t row_bytes = uint64_t(p.y_stride4) * 4 * ops.y.element_bytes();
    const uint64_t max_range = seq.context().properties().limits.maxStorageBufferRange;
    const uint64_t chunk_rows = (max_range / row_bytes) / 64 * 64;
    require(chunk_rows >= 64 || total_rows * row_bytes <= max_range,
            variant + ": an output row of " + std::to_string(row_bytes) + " bytes is too large for this device's " +
                "maxStorageBufferRange (" + std::to_string(max_range) + ")");
    const GpuTensor& bias = ops.bias ? *ops.bias : ops.a;
    const GpuTensor& residual = ops.residual ? *ops.residual : ops.a;
    const GpuTensor& post = ops.post_add ? *ops.post_add : ops.a;
    for (uint64_t begin = 0; begin < total_rows; begin += chunk_rows ? chunk_rows : total_rows) {
        const uint64_t rows = std::min<uint64_t>(chunk_rows ? chunk_rows : total_rows, total_rows - begin);
        params::GemmVec4Params c = p;
        c.M = static_cast<uint32_t>(rows);
        c.m_begin = static_cast<uint32_t>(begin);
        const uint64_t blocks =
            uint64_t((c.N / 4 + block.col4 - 1) / block.col4) * ((rows + block.rows - 1) / block.rows);
        const Grid g = grid_for(blocks, 64);
        std::vector<vk::BufferRef> refs = {ops.a.read(),
                                           ops.wt.read(),
                                           bias.read(),
                                           residual.read(),
                                           ops.y.ref(vk::Access::Write, begin * row_bytes, rows * row_bytes),
                                           post.read()};
        if (unpool) {
            vk::BufferRef offsets = ops.unpool_offsets->read();
            offsets.texel_format = VK_FORMAT_R32_UINT;  // one packed uint per pooled texel
            refs.push_back(offsets);
        }
        seq.dispatch(desc, refs, &c, g.x, g.y);
    }
}

}  // namespace offnet::gpu
