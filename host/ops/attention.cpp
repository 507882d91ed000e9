#include "host/ops/gpu_ops.hpp"

#include <cmath>

#include "params/attention.h"

namespace offnet::gpu {

void attention(vk::CommandSequence& seq, const GpuTensor& q, const GpuTensor& kv, int heads, const GpuTensor& out,
               const AttentionFolded* folded) {
    require(q.shape.size() == 2 && kv.shape.size() == 2, "attention: q must be [N, C] and kv [M, 2C]");
    const int64_t n = q.shape[0], c = q.shape[1], m = kv.shape[0];
    const int64_t kv_cols = folded ? 2 * c + 4 : 2 * c;
    require(kv.shape[1] == kv_cols, "attention: kv " + shape_to_string(kv.shape) + " is not [M, " +
                                        (folded ? std::string("2C + 4") : std::string("2C")) +
                                        "] for C = " + std::to_string(c));
    require(heads >= 1 && c % heads == 0, "attention: C = " + std::to_string(c) + " is not divisible by heads");
    require(m >= 1, "attention: no keys");
    const int64_t d = c / heads;
    // q and the accumulators are 2 x D/4 vec4 registers per invocation.
    require(d % 4 == 0 && d <= 128,
            "attention: head dim " + std::to_string(d) + " is not supported (needs a multiple of 4, at most 128)");
    require(out.numel() == n * c, "attention: output must be [N, C]");
    const bool d64 = d == 64;
    if (folded) {
        require(d64 && heads == 1, "attention: the folded form needs one head of dim 64");
        require(folded->bias.numel() == c && folded->residual.numel() == n * c,
                "attention: folded bias must be [C] and residual [N, C]");
    }
    // Query rows per invocation: each K/V texel fetch then serves that many rows. Head dim 64
    // (every MiT stage) takes attention_d64 (named registers): 16 rows from 2048 queries a head
    // (stages 1-3 at 1280x704: 1.1-1.3x faster than 8 on lavapipe, but its JIT compile takes
    // ~9 s more, so small inputs, the tests' among them, keep 8), else 8; other head dims the
    // generic shader (register arrays, 4 rows: 6+ fell into scratch memory on lavapipe).
    // KernelTuning::attention_queries forces another count (4, 8 or 16 at head dim 64, 1-8 otherwise).
    const uint32_t forced = seq.tuning().attention_queries;
    require(
        forced <= 16 && (d64 || forced <= 8),
        "kernel tuning: attention queries per invocation must be 1, 4, 8 or 16 at head dim 64 and 1-8 otherwise, got " +
            std::to_string(forced));
    // The compact form (KernelTuning::register_blocks) takes one query row: SwiftShader's compiler
    // failed after 5.6 GB on 4, 8 and 16 rows, took 5 s on 2 and 0.3 s on 1.
    const bool compact = compact_register_blocks(seq);
    uint32_t queries_per_invocation = d64 ? (compact ? 1 : n >= 2048 ? 16 : 8) : (compact ? 1 : 4);
    if (forced != 0) queries_per_invocation = forced;
    require(!d64 || queries_per_invocation == 1 || queries_per_invocation == 4 || queries_per_invocation == 8 ||
                queries_per_invocation == 16,
            "kernel tuning: attention queries per invocation must be 1, 4, 8 or 16 at head dim 64, got " +
                std::to_string(queries_per_invocation));
    params::AttentionParams p{static_cast<uint32_t>(n),
                              static_cast<uint32_t>(m),
                              static_cast<uint32_t>(c),
                              static_cast<uint32_t>(heads),
                              static_cast<float>(1.0 / std::sqrt(double(d))),
                              0,
                              0,
                              0};
    if (folded) {
        p.scale = 1.0f;  // folded into K on the host
        p.flags = ATTENTION_KEY_BIAS | ATTENTION_BIAS_RESIDUAL;
    }
    Grid g = grid_for(static_cast<uint64_t>((n + queries_per_invocation - 1) / queries_per_invocation) * heads, 64);
    if (d64) {
        std::vector<VkDescriptorType> types(4, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER);
        types.push_back(VK_DESCRIPTOR_TYPE_STORAGE_BUFFER);
        const vk::PipelineDesc desc =
            output_pipeline(queries_per_invocation == 8 ? "attention_d64"
                                                        : "attention_d64_q" + std::to_string(queries_per_invocation),
                            out, types, sizeof(p), {p.flags});
        // Without the folded form, bias and residual bind q again (never read).
        const GpuTensor& bias = folded ? folded->bias : q;
        const GpuTensor& residual = folded ? folded->residual : q;
        seq.dispatch(desc, {q.read(), kv.read(), bias.read(), residual.read(), out.write()}, &p, g.x, g.y);
        return;
    }
    vk::PipelineDesc desc{"attention",
                          {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                          sizeof(p),
                          {static_cast<uint32_t>(d), queries_per_invocation}};
    seq.dispatch(desc, {q.read(), kv.read(), out.write()}, &p, g.x, g.y);
}

}  // namespace offnet::gpu
