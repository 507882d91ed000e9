#include "host/ops/gemm_vec4_dispatch.hpp"

#include <algorithm>

#include "offnet/error.hpp"
#include "params/linear.h"

namespace offnet::gpu {

GemmBlock gemm_block_for(const std::string& variant, uint32_t /*k*/, const KernelTuning& tuning, bool compact) {
    // Register block of Y per invocation (named accumulators, shaders/include/register_block.glsl),
    // measured on lavapipe with `offnet bench --ops` (same runs, widths 256 and 512). Since the
    // inner product takes an A texel's four k per accumulator, 16 rows x 4 texels beats 16 x 2 on
    // every shape (2048x1024x1024: 62-64 GFLOP/s vs 50-55; stage-4 fc1 512->2048 58 vs 51-54;
    // stage-1 fc1 42 vs 35); before that reorder 16 x 2 won at K >= 1024. 32 x 4 was 5-15%
    // faster again from K = 512 alone, but its JIT compile took ~1 s more a pipeline and the
    // whole network gained nothing measurable (docs/lavapipe-performance.md): not built.
    // KernelTuning::gemm_block_* forces another block (one shaders/variants.txt builds) for
    // benchmarks and tests. The compact form (KernelTuning::register_blocks, resolved per device
    // by the context) is 8 x 4: SwiftShader's compiler took over 5.6 GB and failed on the 16-row
    // implicit-GEMM conv (16 x 2 too), and 92 MB / 0.5 s on 8 x 4.
    GemmBlock b = compact ? GemmBlock{8, 4} : GemmBlock{16, 4};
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

uint32_t gemm_probe_subgroup_size(const DeviceInfo& device) {
    const uint32_t s = device.subgroup_size;
    return device.driver_name == "llvmpipe" && (s == 4 || s == 8 || s == 16) ? s : 0;
}

std::string gemm_variant_name(const std::string& variant, GemmBlock b, const KernelTuning& tuning,
                              uint32_t subgroup_size) {
    if (variant == "gemm_vec4" && tuning.perturb == "linear") return "gemm_vec4_perturbed";
    if (!tuning.gemm_formulation.empty()) {
        // Formulation probes (bench --ops): built for the linear at 16 x 2 and 16 x 4 only.
        const std::string where = "kernel tuning: GEMM formulation '" + tuning.gemm_formulation + "'";
        require(variant == "gemm_vec4", where + " is built for the linear only, not " + variant);
        require(b.rows == 16 && (b.col4 == 2 || b.col4 == 4), where + " is built for 16x2 and 16x4 blocks only");
        const std::string block = "gemm_vec4_r16c" + std::to_string(b.col4);
        if (tuning.gemm_formulation == "mul-add") return block + "_muladd";
        if (tuning.gemm_formulation == "subgroup-a") {
            require(subgroup_size != 0,
                    where + " needs a fixed subgroup size of 4, 8 or 16 (lavapipe's); this device has none");
            return block + "_sg" + std::to_string(subgroup_size);
        }
        throw InvalidArgument(where + " is unknown (expected mul-add or subgroup-a)");
    }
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
    const GemmBlock block = gemm_block_for(variant, p.K, seq.tuning(), compact_register_blocks(seq));
    const uint32_t fixed_subgroup = gemm_probe_subgroup_size(seq.context().info());
    const bool probe = !seq.tuning().gemm_formulation.empty();
    require(!probe || ops.y.element_bytes() == 4, variant + ": the formulation probes write fp32 only");
    std::string name = gemm_variant_name(variant, block, seq.tuning(), fixed_subgroup);
    // Paired 32-byte stores (gemm_vec4.comp, PAIR_STORE) for the plain 16 x 4 block (its name
    // ends in _r16c4: not a formulation probe, not the perturbed linear) where the device has
    // shaderInt64 and every pair of output texels starts at an even texel.
    const bool pair = name.size() > 6 && name.compare(name.size() - 6, 6, "_r16c4") == 0 &&
                      seq.context().info().int64 && (p.N / 4) % 2 == 0 && p.y_stride4 % 2 == 0 && p.y_offset4 % 2 == 0;
    if (pair) name += "_pair";
    const uint32_t subgroup_a = probe && seq.tuning().gemm_formulation == "subgroup-a" ? fixed_subgroup : 0;
    const bool unpool = variant.rfind("conv2d_vec4_unpool2", 0) == 0;
    require(unpool == (ops.unpool_offsets != nullptr), variant + ": unpool offsets go with the unpool variant only");
    std::vector<VkDescriptorType> types = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                           VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER};
    if (unpool) types.push_back(VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER);
    const vk::PipelineDesc desc = output_pipeline(name, ops.y, types, sizeof(p), {p.flags});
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
        const uint64_t col_blocks = (c.N / 4 + block.col4 - 1) / block.col4;
        // subgroup-a: each subgroup takes a row block and subgroup_a column blocks a pass.
        const uint64_t col_items = subgroup_a ? (col_blocks + subgroup_a - 1) / subgroup_a * subgroup_a : col_blocks;
        const uint64_t blocks = col_items * ((rows + block.rows - 1) / block.rows);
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
