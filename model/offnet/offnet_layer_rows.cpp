// offnet validate for OFF-Net: one row per op, each on seeded random inputs of its real shape and
// its real weights, so one faulty shader shows up by name, not as a drift of the final logits.
// Tolerances are those of the op tests (tests/test_ops.cpp), named in core/tolerances.hpp. (OFF-Net
// is not yet a node list; the CNNs' rows are their nodes' own checks, graph::check_nodes.)
#include "model/offnet/offnet_layer_rows.hpp"

#include <array>
#include <cmath>
#include <random>

#include "core/half_float.hpp"
#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/net/engine_gpu.hpp"
#include "model/net/timed_run.hpp"
#include "model/net/validation_row.hpp"
#include "model/offnet/attention_fold.hpp"
#include "model/offnet/decoder_inputs.hpp"
#include "offnet/error.hpp"
#include "offnet/network.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet {

namespace {

// Every row's tolerance is a named entry of core/tolerances.hpp (the op tests' bars).
namespace tol = tolerances;

// One row per op: real weights, seeded random inputs of the op's real shape. With fp16 storage
// every input (weights too) is rounded to binary16 and uploaded as such, the output is stored as
// binary16, the reference sees the same rounded inputs, and the bar is kFp16Op (as the op tests'
// check_op_storages); ops without an "_f16" variant are left out.
struct LayerChecker {
    gpu::Gpu& g;
    const StateDict& st;
    std::vector<ValidationRow>& rows;
    const ValidationOptions& options;
    uint32_t seed = 1;

    bool f16() const { return options.fp16_storage; }
    gpu::Storage storage() const { return f16() ? gpu::Storage::F16 : gpu::Storage::F32; }
    const check::Tolerance& bar(const check::Tolerance& fp32) const { return f16() ? tol::kFp16Op : fp32; }
    // A checkpoint entry as the op sees it (rounded to binary16 under fp16 storage).
    const Tensor& w32(const std::string& n) const {
        auto it = st.tensors.find(n);
        require(it != st.tensors.end(), "validate: checkpoint has no entry '" + n + "'");
        return it->second;
    }
    Tensor w(const std::string& n) const { return f16() ? gpu::round_to_half(w32(n)) : w32(n); }
    Tensor rnd(std::vector<int64_t> shape) {
        Tensor t = random_tensor(std::move(shape), seed++, -1.0f, 1.0f);
        return f16() ? gpu::round_to_half(t) : t;
    }
    gpu::GpuTensor up(const Tensor& t, const char* name) const { return gpu::upload(g, t, name, storage()); }

    template <class F>
    Tensor run(const std::vector<int64_t>& out_shape, TimedRun& timing, F&& record) {
        gpu::GpuTensor y = gpu::empty(g, out_shape, "validate.out", storage());
        timing = run_timed(g, options.timing_repeats, [&](vk::CommandSequence& s) { record(s, y); });
        return gpu::download(y);
    }
    void add(const std::string& name, const Tensor& got, const Tensor& want, const check::Tolerance& t,
             const TimedRun& timing) {
        rows.push_back(timed_row(validation_row(name, got, want, t), timing));
    }

    void linear(const std::string& name, const std::string& weight_prefix, int64_t m, bool residual = false) {
        const Tensor W = w(weight_prefix + ".weight"), b = w(weight_prefix + ".bias");
        Tensor x = rnd({m, W.shape[1]}), res = rnd({m, W.shape[0]});
        Tensor want = ref::linear(x, W, &b, residual ? &res : nullptr);
        auto gx = up(x, "x"), gw = up(gpu::linear_weight_layout(W), "w"), gb = up(b, "b"), gr = up(res, "r");
        TimedRun t;
        Tensor got = run({m, W.shape[0]}, t, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::linear(s, gx, gw, &gb, residual ? &gr : nullptr, y);
        });
        add(name, got, want, bar(tol::kGemm), t);
    }

    void layernorm(const std::string& name, const std::string& prefix, int64_t m, float eps) {
        const Tensor gm = w(prefix + ".weight"), bt = w(prefix + ".bias");
        Tensor x = rnd({m, gm.numel()});
        Tensor want = ref::layernorm(x, gm, bt, eps);
        auto gx = up(x, "x"), gg = up(gm, "g"), gb = up(bt, "b");
        TimedRun t;
        Tensor got = run(x.shape, t, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::layernorm(s, gx, gg, gb, eps, y);
        });
        add(name, got, want, bar(tol::kLayerNorm), t);
    }

    // Conv on tokens as the network runs it (implicit GEMM), vs the direct CPU conv.
    void conv_gemm(const std::string& name, const std::string& prefix, int in_h, int in_w, int stride, int pad) {
        const Tensor W = w(prefix + ".weight"), b = w(prefix + ".bias");
        const int cin = static_cast<int>(W.shape[1]), cout = static_cast<int>(W.shape[0]),
                  k = static_cast<int>(W.shape[2]);
        gpu::Conv2dShape sh{cin, in_h, in_w, cout, k, k, stride, stride, pad, pad, 1};
        sh.input_hwc = sh.output_hwc = true;
        if (!gpu::conv2d_gemm_supported(sh)) return;  // stage 1's 3-channel conv: checked by network.logits
        Tensor x = rnd({1, cin, in_h, in_w});
        Tensor want = ref::chw_to_tokens(ref::conv2d(x, W, &b, {stride, stride, pad, pad, 1}));
        auto gx = up(ref::chw_to_tokens(x), "x"), gw = up(gpu::conv2d_gemm_weight_layout(W), "w"), gb = up(b, "b");
        TimedRun t;
        Tensor got = run(want.shape, t, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::conv2d_gemm(s, sh, gx, gw, gb, y);
        });
        add(name, got, want, bar(tol::kGemm), t);
    }

    void dwconv(const std::string& name, const std::string& prefix, int h, int wd) {
        const Tensor W = w(prefix + ".weight"), b = w(prefix + ".bias");
        const int c = static_cast<int>(W.shape[0]);
        Tensor x = rnd({1, c, h, wd});
        Tensor want = ref::chw_to_tokens(ref::gelu(ref::conv2d(x, W, &b, {1, 1, 1, 1, c})));
        auto gx = up(ref::chw_to_tokens(x), "x"), gw = up(gpu::dwconv_vec4_weight_layout(W), "w"), gb = up(b, "b");
        TimedRun t;
        Tensor got = run(want.shape, t, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::dwconv_vec4(s, {c, h, wd, 3, true}, gx, gw, gb, y);
        });
        add(name, got, want, bar(tol::kDwconv), t);
    }

    void attention(const std::string& name, int64_t n, int64_t m, int64_t c, int heads) {
        if (f16() && c / heads != 64) return;  // only the head-dim-64 kernels have an fp16 form
        Tensor q = rnd({n, c}), kv = rnd({m, 2 * c});
        const auto [k, v] = ref::split_kv(kv);
        Tensor want = ref::attention(q, k, v, heads);
        auto gq = up(q, "q"), gkv = up(kv, "kv");
        TimedRun t;
        Tensor got = run({n, c}, t, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::attention(s, gq, gkv, heads, y);
        });
        add(name, got, want, bar(tol::kAttention), t);
    }

    // A folded single-head block (model/offnet/attention_fold.hpp) as the device runs it (kv linear
    // with the folded weights, then attention with key bias, proj bias and residual) vs the literal
    // q, kv, attention and proj on the CPU. Three fp32 linears and an attention: GEMM tolerances.
    // fp32 only: the folded attention has no fp16 form (the fp16 network keeps it in fp32).
    void attention_folded(const std::string& name, const std::string& prefix, int64_t n, int64_t m, int64_t c) {
        if (f16()) return;
        Tensor t = rnd({n, c}), r = rnd({m, c}), x = rnd({n, c});
        Tensor q = ref::linear(t, w32(prefix + "attn.q.weight"), &w32(prefix + "attn.q.bias"));
        const auto [k, v] =
            ref::split_kv(ref::linear(r, w32(prefix + "attn.kv.weight"), &w32(prefix + "attn.kv.bias")));
        Tensor want = ref::linear(ref::attention(q, k, v, 1), w32(prefix + "attn.proj.weight"),
                                  &w32(prefix + "attn.proj.bias"), &x);
        auto [fw, fb] = fold_attention(st, prefix, static_cast<int>(c));
        auto gt = gpu::upload(g, t, "t"), gr = gpu::upload(g, r, "r"), gx = gpu::upload(g, x, "x");
        auto gfw = gpu::upload(g, gpu::linear_weight_layout(fw), "kvfold.w"), gfb = gpu::upload(g, fb, "kvfold.b");
        auto gbp = gpu::upload(g, w32(prefix + "attn.proj.bias"), "proj.b");
        auto gkv = gpu::empty(g, {m, 2 * c + 4}, "kvfold");
        TimedRun timing;
        Tensor got = run({n, c}, timing, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::linear(s, gr, gfw, &gfb, nullptr, gkv);
            gpu::AttentionFolded folded{gbp, gx};
            gpu::attention(s, gt, gkv, 1, y, &folded);
        });
        add(name, got, want, tol::kGemm, timing);
    }

    // The folded decoder's tail (gpu::decoder_head) with the checkpoint's prediction weights vs
    // its CPU composition (three upsamplings, sum, ReLU, linear); tolerance of the op test. fp32
    // only (no fp16 form).
    void decoder_head(const std::string& name, int h, int wd, const int low_h[3], const int low_w[3]) {
        const Tensor& pw = w32("head.linear_pred.weight");  // [classes, D, 1, 1]
        if (pw.shape[0] > 4 || f16()) return;               // the device network refuses these itself
        const int64_t d = pw.shape[1];
        const auto [pred, bias] = gpu::decoder_head_weight_layout(pw, w32("head.linear_pred.bias"));
        Tensor z1 = rnd({int64_t(h) * wd, d});
        Tensor low[3];
        for (int i = 0; i < 3; ++i) low[i] = rnd({int64_t(low_h[i]) * low_w[i], d});
        const Tensor* lowp[3] = {&low[0], &low[1], &low[2]};
        Tensor want = ref::decoder_head(z1, h, wd, lowp, low_h, low_w, pred, bias);
        auto gz = gpu::upload(g, z1, "z1"), gp = gpu::upload(g, pred, "pred"), gb = gpu::upload(g, bias, "pred.b");
        gpu::GpuTensor gl[3];
        for (int i = 0; i < 3; ++i) gl[i] = gpu::upload(g, low[i], "low");
        const gpu::GpuTensor* glp[3] = {&gl[0], &gl[1], &gl[2]};
        TimedRun t;
        Tensor got = run({int64_t(h) * wd, 4}, t, [&](vk::CommandSequence& s, const gpu::GpuTensor& y) {
            gpu::decoder_head(s, gz, h, wd, glp, low_h, low_w, gp, gb, y);
        });
        add(name, got, want, tol::kDecoderHead, t);
    }
};

}  // namespace

std::vector<ValidationRow> offnet_validate_layers(Engine& engine, const StateDict& state, int width, int height,
                                                  const ValidationOptions& options) {
    NetConfig cfg = derive_net_config(state);
    validate_state_dict(state, cfg);
    std::vector<ValidationRow> rows;
    LayerChecker lc{engine_gpu(engine), state, rows, options};
    int h = height / 4, w = width / 4;
    for (int s = 1; s <= cfg.stages; ++s) {  // an ablation variant's stages (NetConfig::stages)
        const int i = s - 1, c = cfg.dims[i], sr = cfg.sr_ratios[i];
        const std::string pe = "patch_embed" + std::to_string(s);
        if (s > 1) {
            lc.conv_gemm(pe + ".proj", pe + ".proj", h * 2, w * 2, 2, 1);
        }
        const int64_t n = int64_t(h) * w, m = sr > 1 ? int64_t(h / sr) * (w / sr) : n;
        lc.layernorm(pe + ".norm", pe + ".norm", n, 1e-5f);
        if (s == 1 && cfg.depth_stream) lc.layernorm("patch_embed1_depth.norm", "patch_embed1_depth.norm", n, 1e-5f);
        for (int j = 0; j < cfg.depths[i]; ++j) {
            const std::string p = "block" + std::to_string(s) + "." + std::to_string(j) + ".";
            lc.layernorm(p + "norm1", p + "norm1", n, 1e-6f);
            lc.linear(p + "attn.q", p + "attn.q", n);
            if (sr > 1) {
                lc.conv_gemm(p + "attn.sr", p + "attn.sr", h, w, sr, 0);
                lc.layernorm(p + "attn.norm", p + "attn.norm", m, 1e-5f);
            }
            lc.linear(p + "attn.kv", p + "attn.kv", m);
            lc.attention(p + "attn.attention", n, m, c, cfg.heads[i]);
            lc.linear(p + "attn.proj", p + "attn.proj", n, true);
            if (attention_foldable(cfg, s)) lc.attention_folded(p + "attn (q, kv, proj folded)", p, n, m, c);
            lc.layernorm(p + "norm2", p + "norm2", n, 1e-6f);
            lc.linear(p + "mlp.fc1", p + "mlp.fc1", n);
            lc.dwconv(p + "mlp.dwconv", p + "mlp.dwconv.dwconv", h, w);
            lc.linear(p + "mlp.fc2", p + "mlp.fc2", n, true);
        }
        lc.layernorm("norm" + std::to_string(s), "norm" + std::to_string(s), n, 1e-6f);
        if (s == 1 && cfg.cross_attention) lc.linear("cam.fc", "cam.fc", n);
        h /= 2;
        w /= 2;
    }
    for (int i = 1; i <= cfg.stages; ++i) {
        const int64_t n = int64_t(height / (4 << (i - 1))) * (width / (4 << (i - 1)));
        lc.linear("head.linear_c" + std::to_string(i), "head.linear_c" + std::to_string(i) + ".proj", n);
    }
    {
        // The stages a variant lacks enter as one pixel of zeros, as in the forward pass.
        const std::array<DecoderMapSize, 4> maps = decoder_input_sizes(cfg, width, height);
        const int low_h[3] = {maps[1].h, maps[2].h, maps[3].h}, low_w[3] = {maps[1].w, maps[2].w, maps[3].w};
        lc.decoder_head("head (upsampling sum, ReLU, prediction)", maps[0].h, maps[0].w, low_h, low_w);
    }
    return rows;
}

}  // namespace offnet
