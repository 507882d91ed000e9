// Kernel benchmarks: see include/offnet/kernel_benchmarks.hpp.
#include <algorithm>
#include <functional>
#include <memory>
#include <utility>

#include "host/gpu_tensor.hpp"
#include "host/ops/gemm_vec4_dispatch.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/device_conv.hpp"
#include "model/net/engine_gpu.hpp"
#include "offnet/kernel_benchmarks.hpp"

namespace offnet {
namespace {

struct KernelCase {
    std::string name;
    double flops;
    double bytes;
    std::function<void(vk::CommandSequence&)> record;
};

// `record` under `tuning`, the sequence's own tuning restored after: a probe's forced variant.
std::function<void(vk::CommandSequence&)> with_tuning(const KernelTuning& tuning,
                                                      std::function<void(vk::CommandSequence&)> record) {
    return [tuning, record = std::move(record)](vk::CommandSequence& s) {
        const KernelTuning before = s.tuning();
        s.set_tuning(tuning);
        record(s);
        s.set_tuning(before);
    };
}

// One kernel's recorded command sequence, replayed by the timing rounds.
struct RecordedKernel {
    RecordedKernel(gpu::Gpu& g, const KernelCase& op) : seq(g.ctx, g.pipelines) {
        seq.begin();
        op.record(seq);
        seq.mark(op.name);
        seq.end();
    }
    // GPU time of one replay in ms (its one marked stage).
    double replay_ms() {
        seq.submit_and_wait();
        const auto t = seq.stage_times_ms();
        return t.empty() ? 1e30 : t[0].second;
    }
    vk::CommandSequence seq;
};

// Best GPU time of each kernel over `rounds` rounds after one warm-up (JIT compilation, first
// touch). Each round replays every kernel once, in turn: the VMs this runs on drift in speed by
// 2x within seconds, so kernels compared in one run see the same phases (timing one kernel's
// rounds after another's compared phases, not kernels).
std::vector<double> time_kernels(gpu::Gpu& g, const std::vector<const KernelCase*>& ops, int rounds) {
    std::vector<std::unique_ptr<RecordedKernel>> recorded;
    for (const KernelCase* op : ops) {
        recorded.push_back(std::make_unique<RecordedKernel>(g, *op));
        recorded.back()->replay_ms();  // warm-up
    }
    std::vector<double> best(ops.size(), 1e30);
    for (int r = 0; r < rounds; ++r)
        for (size_t i = 0; i < recorded.size(); ++i) best[i] = std::min(best[i], recorded[i]->replay_ms());
    return best;
}

// The reference GEMM (2048x1024x1024): the first kernel benchmark, what reference_gemm times
// alone (without making every other kernel's tensors), and the first shape of the formulation
// probes. The case's lambda holds the tensors.
struct ReferenceGemm {
    int64_t m = 2048, k = 1024, n = 1024;
    gpu::GpuTensor a, w, y;
};
ReferenceGemm reference_gemm_tensors(gpu::Gpu& g) {
    ReferenceGemm r;
    r.a = gpu::upload(g, random_tensor({r.m, r.k}, 13), "gemm_a");
    r.w = gpu::upload(g, random_tensor({r.k, r.n}, 14), "gemm_w");
    r.y = gpu::empty(g, {r.m, r.n}, "gemm_y");
    return r;
}
KernelCase reference_gemm_case(const ReferenceGemm& r) {
    return {"gemm 2048x1024x1024", 2.0 * r.m * r.k * r.n, 4.0 * (r.m * r.k + r.k * r.n + r.m * r.n),
            [a = r.a, w = r.w, y = r.y](vk::CommandSequence& s) { gpu::linear(s, a, w, nullptr, nullptr, y); }};
}

}  // namespace

std::vector<KernelTiming> run_kernel_benchmarks(Engine& engine, int rounds, const std::string& only,
                                                const std::function<void(const KernelTiming&)>& on_result) {
    require(rounds >= 1, "kernel benchmarks: rounds must be at least 1");
    gpu::Gpu& g = engine_gpu(engine);
    const int64_t h = 176, w = 320, n = h * w, c = 64, hidden = 256, m = (h / 8) * (w / 8);
    auto rnd = [&](std::vector<int64_t> shape, uint32_t seed, const char* name) {
        return gpu::upload(g, random_tensor(std::move(shape), seed), name);
    };
    auto x = rnd({n, c}, 1, "x"), res = rnd({n, c}, 2, "residual"), y = gpu::empty(g, {n, c}, "y");
    auto wcc = rnd({c, c}, 3, "w64x64"), wch = rnd({c, hidden}, 4, "w64x256"), whc = rnd({hidden, c}, 5, "w256x64");
    auto bc = rnd({c}, 6, "bias64"), bh = rnd({hidden}, 7, "bias256");
    auto hid = rnd({n, hidden}, 8, "hidden"), hid_out = gpu::empty(g, {n, hidden}, "hidden_out");
    auto kv = rnd({m, 2 * c}, 9, "kv");
    auto taps = rnd({9, hidden}, 10, "dw_taps");
    auto image = rnd({704 * 1280, 4}, 11, "image_tokens"), pe_w = rnd({7 * 7 * 4, c}, 12, "pe_w");
    const gpu::SpaceToDepthShape s2d_shape = gpu::space_to_depth_for_conv(704, 1280, 7, 4, 3);
    auto rgb = rnd({1, 3, 704, 1280}, 19, "rgb"), s2d_w = rnd({2 * 2 * 48, c}, 20, "pe_w_s2d");
    auto s2d = gpu::empty(g, {int64_t(s2d_shape.blocks_h) * s2d_shape.blocks_w, 48}, "s2d_tokens");
    // Stage 3 and 4 MLP shapes (fc1: 320 -> 1280 on 3520 tokens, 512 -> 2048 on 880).
    auto x3 = rnd({3520, 320}, 15, "x3"), w3 = rnd({320, 1280}, 16, "w320x1280"),
         y3 = gpu::empty(g, {3520, 1280}, "y3");
    auto x4 = rnd({880, 512}, 17, "x4"), w4 = rnd({512, 2048}, 18, "w512x2048"), y4 = gpu::empty(g, {880, 2048}, "y4");
    const double f4 = 4.0;
    const ReferenceGemm ref = reference_gemm_tensors(g);
    std::vector<KernelCase> cases = {
        reference_gemm_case(ref),
        {"linear 64->64 +bias +residual", 2.0 * n * c * c, f4 * (3 * n * c + c * c),
         [&](vk::CommandSequence& s) { gpu::linear(s, x, wcc, &bc, &res, y); }},
        {"linear 64->256 +bias (fc1)", 2.0 * n * c * hidden, f4 * (n * c + n * hidden + c * hidden),
         [&](vk::CommandSequence& s) { gpu::linear(s, x, wch, &bh, nullptr, hid_out); }},
        {"linear 256->64 +bias +residual", 2.0 * n * hidden * c, f4 * (n * hidden + 2 * n * c + c * hidden),
         [&](vk::CommandSequence& s) { gpu::linear(s, hid, whc, &bc, &res, y); }},
        {"linear 320->1280 (stage3 fc1)", 2.0 * 3520 * 320 * 1280, f4 * (3520 * 320 + 320 * 1280 + 3520 * 1280),
         [&](vk::CommandSequence& s) { gpu::linear(s, x3, w3, nullptr, nullptr, y3); }},
        {"linear 512->2048 (stage4 fc1)", 2.0 * 880 * 512 * 2048, f4 * (880 * 512 + 512 * 2048 + 880 * 2048),
         [&](vk::CommandSequence& s) { gpu::linear(s, x4, w4, nullptr, nullptr, y4); }},
        {"layernorm 64", 0, f4 * 2 * n * c, [&](vk::CommandSequence& s) { gpu::layernorm(s, x, bc, bc, 1e-6f, y); }},
        {"dwconv3x3 + gelu 256", 2.0 * n * hidden * 9, f4 * 2 * n * hidden,
         [&](vk::CommandSequence& s) {
             gpu::dwconv_vec4(s, {int(hidden), int(h), int(w), 3, true}, hid, taps, bh, hid_out);
         }},
        {"dwconv3x3 256 (no gelu)", 2.0 * n * hidden * 9, f4 * 2 * n * hidden,
         [&](vk::CommandSequence& s) {
             gpu::dwconv_vec4(s, {int(hidden), int(h), int(w), 3, false}, hid, taps, bh, hid_out);
         }},
        {"attention N=56320 M=880 C=64", 4.0 * n * m * c, f4 * (2 * n * c + 2 * m * c),
         [&](vk::CommandSequence& s) { gpu::attention(s, x, kv, 1, y); }},
        // Stage 1's patch embedding as it was (one 4-channel texel a tap), and as the network
        // runs it: space-to-depth tokens (177 x 321 x 48) and a 2x2 conv over them. FLOPs count
        // the 7x7x4 conv in both, so the GFLOP/s compare.
        {"patch_embed1 conv 7x7/4 4->64", 2.0 * n * c * 49 * 4, f4 * (704 * 1280 * 4 + n * c),
         [&](vk::CommandSequence& s) {
             gpu::Conv2dShape cs{4, 704, 1280, int(c), 7, 7, 4, 4, 3, 3, 1};
             cs.input_hwc = cs.output_hwc = true;
             gpu::conv2d_gemm(s, cs, image, pe_w, bc, y);
         }},
        {"patch_embed1 space-to-depth + 2x2 48->64", 2.0 * n * c * 49 * 4, f4 * (704 * 1280 * 3 + n * c),
         [&](vk::CommandSequence& s) {
             gpu::space_to_depth(s, rgb, 3, 704, 1280, s2d_shape, s2d);
             gpu::Conv2dShape cs{48, s2d_shape.blocks_h, s2d_shape.blocks_w, int(c), 2, 2, 1, 1, 0, 0, 1};
             cs.input_hwc = cs.output_hwc = true;
             gpu::conv2d_gemm(s, cs, s2d, s2d_w, bc, y);
         }},
    };
    // The CNNs' 3x3 stride-1 convs (FuseNet's VGG levels 3-5 and their like in SNE-RoadSeg) as
    // the implicit GEMM and as Winograd F(2x2, 3x3) and F(4x4, 3x3). FLOPs count the direct conv
    // in every row, so the GFLOP/s are effective ones and compare.
    for (const int64_t level : {0, 1, 2}) {
        const int64_t ch = level == 0 ? 64 : level == 1 ? 256 : 512, ph = 176 >> level, pw = 320 >> level;
        const std::string shape =
            std::to_string(ch) + "->" + std::to_string(ch) + " " + std::to_string(ph) + "x" + std::to_string(pw);
        gpu::Conv2dShape cs{int(ch), int(ph), int(pw), int(ch), 3, 3, 1, 1, 1, 1, 1};
        cs.input_hwc = cs.output_hwc = true;
        const Tensor weight = random_tensor({ch, ch, 3, 3}, 30 + uint32_t(level));
        auto cx = rnd({ph * pw, ch}, 40 + uint32_t(level), "conv_x"), cy = gpu::empty(g, {ph * pw, ch}, "conv_y");
        auto cb = rnd({ch}, 50 + uint32_t(level), "conv_bias");
        auto w_gemm = gpu::upload(g, gpu::conv2d_gemm_weight_layout(weight), "conv_w_gemm");
        const double flops = 2.0 * ph * pw * ch * ch * 9, bytes = f4 * (2.0 * ph * pw * ch + 9.0 * ch * ch);
        cases.push_back({"conv3x3 " + shape + " implicit GEMM", flops, bytes, [=](vk::CommandSequence& s) {
                             gpu::conv2d_gemm(s, cs, cx, w_gemm, cb, cy, {}, {nullptr, true});
                         }});
        const gpu::WinogradScratch scratch = blocks::winograd_scratch(g, int(pw), int(ch));  // as the networks'
        for (const int m : {2, 4}) {
            const std::vector<gpu::GpuTensor> u = gpu::upload_winograd_weight(g, weight, m, "conv_u");
            cases.push_back({"conv3x3 " + shape + (m == 2 ? " winograd23" : " winograd43"), flops, bytes,
                             [=](vk::CommandSequence& s) {
                                 gpu::conv2d_winograd(s, cs, cx, u, cb, cy, scratch, {}, {nullptr, true});
                             }});
        }
    }
    // GEMM formulation probes (docs/lavapipe-performance.md, "GEMM formulations"): the same
    // linears with the fma() inner product (the default), the old mul+add one, and A broadcast
    // across the subgroup (lavapipe only, where the subgroup size is fixed), at 16 x 2 and 16 x 4.
    std::vector<std::string> formulations = {"fma", "mul-add"};
    if (gpu::gemm_probe_subgroup_size(g.ctx.info()) != 0) formulations.push_back("subgroup-a");
    struct ProbeShape {
        std::string name;
        int64_t m, k, n;
        const gpu::GpuTensor *a, *w;
        gpu::GpuTensor y;
    };
    std::vector<ProbeShape> probe_shapes = {{"2048x1024x1024", ref.m, ref.k, ref.n, &ref.a, &ref.w, ref.y},
                                            {"stage1 fc1 56320x64x256", n, c, hidden, &x, &wch, hid_out},
                                            {"stage4 fc1 880x512x2048", 880, 512, 2048, &x4, &w4, y4}};
    for (const ProbeShape& shape : probe_shapes) {
        for (const uint32_t col4 : {2u, 4u}) {
            for (const std::string& f : formulations) {
                KernelTuning t;
                t.gemm_block_rows = 16;
                t.gemm_block_col4 = col4;
                if (f != "fma") t.gemm_formulation = f;
                const double m = double(shape.m), k = double(shape.k), nn = double(shape.n);
                cases.push_back({"probe " + shape.name + " 16x" + std::to_string(col4) + " " + f, 2.0 * m * k * nn,
                                 f4 * (m * k + k * nn + m * nn), with_tuning(t, [shape](vk::CommandSequence& s) {
                                     gpu::linear(s, *shape.a, *shape.w, nullptr, nullptr, shape.y);
                                 })});
            }
        }
    }
    // Attention probes (docs/lavapipe-performance.md, "Attention"): stage 1's shape with 8 and
    // with 16 query rows an invocation (the network takes 16 from 2048 queries a head; which is
    // faster depends on the CPU's registers and caches).
    for (const uint32_t queries : {8u, 16u}) {
        KernelTuning t;
        t.attention_queries = queries;
        cases.push_back({"probe attention N=56320 M=880 C=64 q" + std::to_string(queries), 4.0 * n * m * c,
                         f4 * (2 * n * c + 2 * m * c),
                         with_tuning(t, [&x, &kv, &y](vk::CommandSequence& s) { gpu::attention(s, x, kv, 1, y); })});
    }
    std::string names;
    std::vector<const KernelCase*> selected;
    for (const KernelCase& op : cases) {
        names += "\n  " + op.name;
        // The "probe" rows (other blocks and formulations of a kernel, for tuning) run only when
        // `only` names them: a plain run times the kernels the network uses.
        const bool probe = op.name.rfind("probe ", 0) == 0;
        if (op.name.find(only) != std::string::npos && (!probe || only.find("probe") != std::string::npos))
            selected.push_back(&op);
    }
    if (selected.empty()) throw InvalidArgument("--op '" + only + "' matches none of the kernels:" + names);
    const std::vector<double> best = time_kernels(g, selected, rounds);
    std::vector<KernelTiming> out;
    for (size_t i = 0; i < selected.size(); ++i) {
        KernelTiming t{selected[i]->name, best[i], selected[i]->flops, selected[i]->bytes};
        if (on_result) on_result(t);
        out.push_back(t);
    }
    return out;
}

KernelTiming reference_gemm(Engine& engine) {
    gpu::Gpu& g = engine_gpu(engine);
    const KernelCase gemm = reference_gemm_case(reference_gemm_tensors(g));
    return {gemm.name, time_kernels(g, {&gemm}, 3)[0], gemm.flops, gemm.bytes};
}

}  // namespace offnet
