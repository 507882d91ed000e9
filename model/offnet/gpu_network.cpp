// Vulkan forward pass of OFF-Net. Activations stay in token layout [h*w, C] (channel fastest)
// from the input images (turned into 4-channel tokens) to the logits ([h4*w4, 4] tokens, classes
// in columns 0 and 1), which forward() lays out as PyTorch's 1x2xh4xw4 on download.
// The whole pass is recorded once per input size into one CommandSequence and replayed.
//
// Decoder: the per-pixel linear_ci, the bilinear upsampling, the 1x1 fusion conv and the eval
// BatchNorm are all linear, and bilinear weights sum to 1, so
//   BN(fuse(concat_i up(c_i L_i^T + l_i))) = sum_i up(c_i A_i^T + a_i) + shift
// with A_i = diag(s) F_i L_i, a_i = diag(s) F_i l_i, s = gamma / sqrt(var + eps),
// shift = beta - mean * s, F_i the fusion weight's column slice for c_i. Each A_i is applied at
// the stage's own resolution, then upsampled and accumulated: no 1024-channel concat buffer and
// ~29 GFLOP less at 1280x704. The CPU reference does it the literal way; parity tests compare.
// An ablation variant of N < 4 stages (NetConfig::stages) has A_1..A_N; decoder_head's inputs of
// the stages it lacks are one 1x1 map of zeros (its bilinear upsampling adds 0 everywhere).
#include <algorithm>
#include <array>
#include <cmath>
#include <set>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/net/engine_gpu.hpp"
#include "model/offnet/attention_fold.hpp"
#include "model/offnet/decoder_inputs.hpp"
#include "offnet/error.hpp"
#include "offnet/network.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet {

namespace {
constexpr float kEpsPatchAndSr = 1e-5f;
constexpr float kEpsBlock = 1e-6f;
// Stage 1's patch embedding over the 3-channel images (MiT: 7x7, stride 4, padding 3), run as a
// 2x2 conv over their space-to-depth tokens (record_stage).
constexpr int kImageChannels = 3, kPatch1Kernel = 7, kPatch1Stride = 4;
gpu::SpaceToDepthShape image_space_to_depth(int height, int width) {
    return gpu::space_to_depth_for_conv(height, width, kPatch1Kernel, kPatch1Stride, kPatch1Kernel / 2);
}

// The device layout a weight is uploaded in: that of the op that reads it (host/ops/gpu_ops.hpp).
enum class WeightLayout { AsStored, Linear, ConvGemm, ConvGemmSpaceToDepth4, DwconvTaps, DecoderHead };

Tensor to_device_layout(const Tensor& t, WeightLayout layout) {
    switch (layout) {
        case WeightLayout::Linear: return gpu::linear_weight_layout(t);
        case WeightLayout::ConvGemm: return gpu::conv2d_gemm_weight_layout(t);
        case WeightLayout::ConvGemmSpaceToDepth4:
            return gpu::conv2d_gemm_weight_layout(gpu::space_to_depth_conv_weight(t, kPatch1Stride));
        case WeightLayout::DwconvTaps: return gpu::dwconv_vec4_weight_layout(t);
        case WeightLayout::AsStored: return t;
        case WeightLayout::DecoderHead: break;  // derived (decoder_head_weight_layout), never from an entry
    }
    throw Error("GPU network: no conversion to this device layout");
}

// Host-side folding of the decoder (see the file comment), in double.
struct FoldedDecoder {
    Tensor weight[4];  // A_i: [256, E_i]
    Tensor bias[4];    // a_i (+ shift for c1): [256]
};

FoldedDecoder fold_decoder(const StateDict& st, const NetConfig& cfg) {
    auto get = [&](const std::string& n) -> const Tensor& { return st.tensors.at(n); };
    const int d = cfg.decoder_dim;
    const Tensor& fuse = get("head.linear_fuse.conv.weight");  // [d, 4d, 1, 1]
    const Tensor &g = get("head.linear_fuse.bn.weight"), &b = get("head.linear_fuse.bn.bias");
    const Tensor &mean = get("head.linear_fuse.bn.running_mean"), &var = get("head.linear_fuse.bn.running_var");
    std::vector<double> s(d), shift(d);
    for (int o = 0; o < d; ++o) {
        s[o] = g.data[o] / std::sqrt(double(var.data[o]) + 1e-5);
        shift[o] = b.data[o] - mean.data[o] * s[o];
    }
    FoldedDecoder out;
    const int64_t width = int64_t(cfg.stages) * d;  // the fusion conv's input channels
    for (int i = 0; i < cfg.stages; ++i) {
        const std::string p = "head.linear_c" + std::to_string(i + 1) + ".proj.";
        const Tensor &L = get(p + "weight"), &l = get(p + "bias");  // [d, E_i], [d]
        const int e = cfg.dims[i];
        const int slot = cfg.stages - 1 - i;  // concat order [c_stages, .., c1]
        out.weight[i] = Tensor({d, e});
        out.bias[i] = Tensor({d});
        for (int o = 0; o < d; ++o) {
            const float* frow = fuse.ptr() + int64_t(o) * width + slot * d;
            std::vector<double> acc(e, 0.0);
            double bacc = 0.0;
            for (int j = 0; j < d; ++j) {
                const double f = frow[j];
                const float* lrow = L.ptr() + int64_t(j) * e;
                for (int k = 0; k < e; ++k) acc[k] += f * lrow[k];
                bacc += f * l.data[j];
            }
            for (int k = 0; k < e; ++k) out.weight[i].data[int64_t(o) * e + k] = static_cast<float>(s[o] * acc[k]);
            out.bias[i].data[o] = static_cast<float>(s[o] * bacc + (i == 0 ? shift[o] : 0.0));
        }
    }
    return out;
}

// Entries of a folded attention block that its kvfold weight replaces (proj.bias stays: the
// attention's epilogue adds it).
bool folded_away(const NetConfig& cfg, const std::string& name) {
    if (name.rfind("block", 0) != 0 || name.size() < 6) return false;
    const int stage = name[5] - '0';
    if (stage < 1 || stage > 4 || !attention_foldable(cfg, stage)) return false;
    for (const char* part : {".attn.q.", ".attn.kv.", ".attn.proj.weight"})
        if (name.find(part) != std::string::npos) return true;
    return false;
}

}  // namespace

struct GpuNetwork::Impl {
    Engine& engine;
    NetConfig config;
    ModelInfo info;
    int width, height;
    const StateDict& state;  // read while recording (the constructor's lifetime)
    // Device weights by name, each in the layout of the op that reads it (WeightLayout), uploaded
    // the first time a recorded op names it; `consumed` lists the checkpoint entries they came from.
    std::map<std::string, std::pair<WeightLayout, gpu::GpuTensor>> weights;
    std::set<std::string> consumed;
    std::vector<gpu::GpuTensor> activations;  // every buffer the recording uses, for accounting
    gpu::GpuTensor rgb, sn, logits_tokens;    // logits as [h4*w4, 4] tokens (classes 0, 1 + padding)
    gpu::GpuTensor image_tokens;              // rgb or sn as space-to-depth tokens (record_stage)
    gpu::GpuTensor c[4];
    std::unique_ptr<vk::CommandSequence> seq;
    uint64_t bytes = 0;
    bool profile = false;                      // a timestamp after every op instead of every stage
    gpu::Storage storage = gpu::Storage::F32;  // of weights and most activations (fp16_storage)
    std::map<std::string, double> flops;       // per op label (both stage-1 streams summed)
    std::map<std::string, double> traffic;     // minimum bytes moved, per op label

    // `f`: floating-point operations of the op (2 per multiply-add), for achieved GFLOP/s;
    // `tensors`: every tensor the op reads or writes (bytes = their sizes), for achieved GB/s.
    void op_done(vk::CommandSequence& s, const std::string& label, double f,
                 std::initializer_list<const gpu::GpuTensor*> tensors) {
        if (profile) s.mark(label);
        flops[label] += f;
        for (const gpu::GpuTensor* t : tensors) traffic[label] += t->bytes();
    }

    Impl(Engine& e, const StateDict& st, int w, int h)
        : engine(e), config(derive_net_config(st)), info(offnet_model_info(config, &st)), width(w), height(h),
          state(st) {}

    gpu::Gpu& g() { return engine_gpu(engine); }
    // Uploads a weight already in its device layout (the folded ones), counted in bytes.
    void upload_weight(const std::string& name, const Tensor& device_layout, WeightLayout layout) {
        require(!weights.count(name), "GPU network: weight '" + name + "' uploaded twice");
        gpu::GpuTensor t = gpu::upload(g(), device_layout, name, storage);
        bytes += t.buffer->size();
        weights.emplace(name, std::make_pair(layout, std::move(t)));
    }
    // The checkpoint entry `name` in the layout of the op about to read it: converted and uploaded
    // on first use; the same entry asked for in another layout is a wiring error.
    const gpu::GpuTensor& wt(const std::string& name, WeightLayout layout = WeightLayout::AsStored) {
        auto it = weights.find(name);
        if (it == weights.end()) {
            auto entry = state.tensors.find(name);
            require(entry != state.tensors.end(), "GPU network: no weight '" + name + "'");
            upload_weight(name, to_device_layout(entry->second, layout), layout);
            consumed.insert(name);
            it = weights.find(name);
        }
        require(it->second.first == layout, "GPU network: weight '" + name + "' read in two device layouts");
        return it->second.second;
    }
    const gpu::GpuTensor& linear_wt(const std::string& name) { return wt(name, WeightLayout::Linear); }
    const gpu::GpuTensor& conv_gemm_wt(const std::string& name) { return wt(name, WeightLayout::ConvGemm); }
    // An activation in the network's storage (F32 forces float32: tensors that float32-only ops
    // read or write, and the inputs and logits).
    gpu::GpuTensor act(std::vector<int64_t> shape, const std::string& name, bool f32 = false) {
        gpu::GpuTensor t = gpu::empty(g(), std::move(shape), name, f32 ? gpu::Storage::F32 : storage);
        bytes += t.buffer->size();
        activations.push_back(t);
        return t;
    }

    // Per-stage scratch buffers, sized for one stage's token count.
    struct StageBuffers {
        gpu::GpuTensor x, t, q, attn, hidden, hidden_act, reduced, reduced_norm, kv;
        int h = 0, w = 0;
    };

    // Scratch reuse by liveness: the stages run one after another and each stage's scratch is dead
    // once its output is written, so every stage's buffer of one role (x, fc1 output, ...) is a view
    // of one pooled buffer of that role, as large as the largest stage needs; the decoder's z, written
    // after stage 4, is a view of the fc1-output role's buffer. (Barriers follow each buffer's last
    // access, and views of one role share a VkBuffer, so reuse is ordered like any other hazard.)
    struct ScratchShape {
        const char* role;
        std::vector<int64_t> shape;
    };
    std::vector<ScratchShape> stage_scratch(int stage, int h, int w) const {
        const int i = stage - 1;
        const int64_t n = int64_t(h) * w, c = config.dims[i], sr = config.sr_ratios[i];
        const int64_t m = sr > 1 ? (h / sr) * (w / sr) : n;
        std::vector<ScratchShape> out{{"x", {n, c}},
                                      {"ln", {n, c}},
                                      {"attn", {n, c}},
                                      {"fc1", {n, c * config.mlp_ratio}},
                                      {"dwconv_gelu", {n, c * config.mlp_ratio}},
                                      {"kv", {m, attention_foldable(config, stage) ? 2 * c + 4 : 2 * c}}};
        if (!attention_foldable(config, stage)) out.push_back({"q", {n, c}});  // folded blocks need no q
        if (sr > 1) {
            out.push_back({"sr", {m, c}});
            out.push_back({"sr_norm", {m, c}});
        }
        return out;
    }
    std::map<std::string, gpu::GpuTensor> scratch;  // one buffer per role (allocate_scratch)
    std::vector<int64_t> decoder_z_shape() const { return {int64_t(height / 4) * (width / 4), config.decoder_dim}; }
    void allocate_scratch() {
        std::map<std::string, int64_t> largest;  // elements per role over the stages (and z)
        for (int st = 1; st <= config.stages; ++st)
            for (const ScratchShape& r : stage_scratch(st, (height / 4) >> (st - 1), (width / 4) >> (st - 1)))
                largest[r.role] = std::max(largest[r.role], shape_numel(r.shape));
        largest["fc1"] = std::max(largest["fc1"], shape_numel(decoder_z_shape()));
        for (const auto& [role, numel] : largest) scratch[role] = act({numel}, std::string("scratch.") + role);
    }
    gpu::GpuTensor scratch_view(const std::string& role, std::vector<int64_t> shape) {
        return gpu::view_as(scratch.at(role), std::move(shape));
    }

    StageBuffers make_stage_buffers(int stage, int h, int w) {
        StageBuffers b;
        b.h = h;
        b.w = w;
        for (const ScratchShape& r : stage_scratch(stage, h, w)) {
            const std::string role = r.role;
            gpu::GpuTensor v = scratch_view(role, r.shape);
            (role == "x"             ? b.x
             : role == "ln"          ? b.t
             : role == "attn"        ? b.attn
             : role == "fc1"         ? b.hidden
             : role == "dwconv_gelu" ? b.hidden_act
             : role == "kv"          ? b.kv
             : role == "q"           ? b.q
             : role == "sr"          ? b.reduced
                                     : b.reduced_norm) = std::move(v);
        }
        return b;
    }

    // Records one MiT stage: patch embedding of `input` (the stage's own, or `embedding`: the
    // depth stream's), the blocks, the stage norm into b.x.
    void record_stage(vk::CommandSequence& s, int stage, const gpu::GpuTensor& input, int in_c, int in_h, int in_w,
                      bool input_hwc, StageBuffers& b, const gpu::GpuTensor& out, const std::string& embedding = "") {
        const int i = stage - 1;
        const int c = config.dims[i], sr = config.sr_ratios[i];
        const std::string pe = embedding.empty() ? "patch_embed" + std::to_string(stage) : embedding;
        const int k = stage == 1 ? kPatch1Kernel : 3, st = stage == 1 ? kPatch1Stride : 2;
        gpu::Conv2dShape conv{in_c, in_h, in_w, c, k, k, st, st, k / 2, k / 2, 1};
        conv.input_hwc = conv.output_hwc = true;
        // The work of the conv as the model defines it (a 1- or 3-channel image counted as 4).
        const double conv_flops = 2.0 * conv.out_h() * conv.out_w() * c * k * k * (input_hwc ? in_c : 4);
        // Stage 1's input is a 3-channel CHW image: its 4x4 space-to-depth tokens (48 channels),
        // and the 7x7 stride-4 conv becomes a 2x2 stride-1 conv over them
        // (space_to_depth_conv_weight): 12 texels a tap instead of one.
        const gpu::GpuTensor* conv_in = &input;
        gpu::GpuTensor s2d;
        if (!input_hwc) {
            const gpu::SpaceToDepthShape sd = image_space_to_depth(in_h, in_w);
            const int width = gpu::space_to_depth_token_width(in_c, sd.block);
            s2d = gpu::view_as(image_tokens, {int64_t(sd.blocks_h) * sd.blocks_w, width});
            gpu::space_to_depth(s, input, in_c, in_h, in_w, sd, s2d);
            conv_in = &s2d;
            conv = gpu::Conv2dShape{width, sd.blocks_h, sd.blocks_w, c, sd.taps, sd.taps, 1, 1, 0, 0, 1};
            conv.input_hwc = conv.output_hwc = true;
        }
        const gpu::GpuTensor& pe_w =
            wt(pe + ".proj.weight", input_hwc ? WeightLayout::ConvGemm : WeightLayout::ConvGemmSpaceToDepth4);
        gpu::conv2d_gemm(s, conv, *conv_in, pe_w, wt(pe + ".proj.bias"), b.t);
        op_done(s, pe + ".proj", conv_flops, {conv_in, &pe_w, &wt(pe + ".proj.bias"), &b.t});
        gpu::layernorm(s, b.t, wt(pe + ".norm.weight"), wt(pe + ".norm.bias"), kEpsPatchAndSr, b.x);
        op_done(s, pe + ".norm", 0, {&b.t, &b.x});
        // Tokens of the reduced (sr x sr strided) map: floor division, as the conv.
        const int64_t reduced_h = b.h / sr, reduced_w = b.w / sr;
        const double n = double(b.h) * b.w, m = sr > 1 ? double(reduced_h * reduced_w) : n;
        const double hidden4 = double(c) * config.mlp_ratio;
        for (int j = 0; j < config.depths[i]; ++j) {
            const std::string p = "block" + std::to_string(stage) + "." + std::to_string(j) + ".";
            gpu::layernorm(s, b.x, wt(p + "norm1.weight"), wt(p + "norm1.bias"), kEpsBlock, b.t);
            op_done(s, p + "norm1", 0, {&b.x, &b.t});
            const bool folded = attention_foldable(config, stage);
            if (!folded) {
                const gpu::GpuTensor& wq = linear_wt(p + "attn.q.weight");
                gpu::linear(s, b.t, wq, &wt(p + "attn.q.bias"), nullptr, b.q);
                op_done(s, p + "attn.q", 2.0 * n * c * c, {&b.t, &wq, &b.q});
            }
            const gpu::GpuTensor* src = &b.t;
            if (sr > 1) {
                gpu::Conv2dShape red{c, b.h, b.w, c, sr, sr, sr, sr, 0, 0, 1};
                red.input_hwc = red.output_hwc = true;
                const gpu::GpuTensor& wsr = conv_gemm_wt(p + "attn.sr.weight");
                gpu::conv2d_gemm(s, red, b.t, wsr, wt(p + "attn.sr.bias"), b.reduced);
                op_done(s, p + "attn.sr", 2.0 * m * c * sr * sr * c, {&b.t, &wsr, &b.reduced});
                gpu::layernorm(s, b.reduced, wt(p + "attn.norm.weight"), wt(p + "attn.norm.bias"), kEpsPatchAndSr,
                               b.reduced_norm);
                op_done(s, p + "attn.norm", 0, {&b.reduced, &b.reduced_norm});
                src = &b.reduced_norm;
            }
            if (folded) {
                // q and proj folded into the kv linear (fold_attention); x + attention -> attn.
                const gpu::GpuTensor& wkv = wt(p + "attn.kvfold.weight", WeightLayout::Linear);
                gpu::linear(s, *src, wkv, &wt(p + "attn.kvfold.bias"), nullptr, b.kv);
                op_done(s, p + "attn.kv", 2.0 * m * c * (2 * c + 4), {src, &wkv, &b.kv});
                gpu::AttentionFolded epilogue{wt(p + "attn.proj.bias"), b.x};
                gpu::attention(s, b.t, b.kv, 1, b.attn, &epilogue);
                op_done(s, p + "attn.attention", 4.0 * n * m * c, {&b.t, &b.kv, &b.x, &b.attn});
                std::swap(b.x, b.attn);
            } else {
                const gpu::GpuTensor& wkv = linear_wt(p + "attn.kv.weight");
                gpu::linear(s, *src, wkv, &wt(p + "attn.kv.bias"), nullptr, b.kv);
                op_done(s, p + "attn.kv", 2.0 * m * c * 2 * c, {src, &wkv, &b.kv});
                gpu::attention(s, b.q, b.kv, config.heads[i], b.attn);
                op_done(s, p + "attn.attention", 4.0 * n * m * c, {&b.q, &b.kv, &b.attn});
                // x += proj(attn): written to t, then t is the new x (swap roles to avoid aliasing).
                const gpu::GpuTensor& wproj = linear_wt(p + "attn.proj.weight");
                gpu::linear(s, b.attn, wproj, &wt(p + "attn.proj.bias"), &b.x, b.t);
                op_done(s, p + "attn.proj", 2.0 * n * c * c, {&b.attn, &wproj, &b.x, &b.t});
                std::swap(b.x, b.t);
            }
            gpu::layernorm(s, b.x, wt(p + "norm2.weight"), wt(p + "norm2.bias"), kEpsBlock, b.t);
            op_done(s, p + "norm2", 0, {&b.x, &b.t});
            const gpu::GpuTensor& wfc1 = linear_wt(p + "mlp.fc1.weight");
            gpu::linear(s, b.t, wfc1, &wt(p + "mlp.fc1.bias"), nullptr, b.hidden);
            op_done(s, p + "mlp.fc1", 2.0 * n * c * hidden4, {&b.t, &wfc1, &b.hidden});
            const int hidden = c * config.mlp_ratio;
            gpu::dwconv_vec4(s, {hidden, b.h, b.w, 3, /*gelu=*/true}, b.hidden,
                             wt(p + "mlp.dwconv.dwconv.weight", WeightLayout::DwconvTaps),
                             wt(p + "mlp.dwconv.dwconv.bias"), b.hidden_act);
            op_done(s, p + "mlp.dwconv_gelu", 2.0 * n * hidden4 * 9, {&b.hidden, &b.hidden_act});
            const gpu::GpuTensor& wfc2 = linear_wt(p + "mlp.fc2.weight");
            gpu::linear(s, b.hidden_act, wfc2, &wt(p + "mlp.fc2.bias"), &b.x, b.t);
            op_done(s, p + "mlp.fc2", 2.0 * n * hidden4 * c, {&b.hidden_act, &wfc2, &b.x, &b.t});
            std::swap(b.x, b.t);
        }
        const std::string stage_norm = "norm" + std::to_string(stage);
        gpu::layernorm(s, b.x, wt(stage_norm + ".weight"), wt(stage_norm + ".bias"), kEpsBlock, out);
    }

    void record() {
        const int h4 = height / 4, w4 = width / 4;
        const int64_t n1 = int64_t(h4) * w4;
        // float32 whatever the storage: the images (chw_to_tokens reads them as floats), the
        // logits, and what the fusion's float32 ops (elementwise, cam_fusion) read and write.
        constexpr bool kF32 = true;
        rgb = act({1, kImageChannels, height, width}, "rgb", kF32);
        sn = act({1, config.second_channels(), height, width}, "sn", kF32);
        // Stage 1's space-to-depth tokens ((h4 + 1) x (w4 + 1) x 48), and later the streams' sum.
        const gpu::SpaceToDepthShape sd = image_space_to_depth(height, width);
        image_tokens =
            act({std::max(int64_t(height) * width * 4, int64_t(sd.blocks_h) * sd.blocks_w *
                                                           gpu::space_to_depth_token_width(kImageChannels, sd.block))},
                "image_tokens", kF32);
        logits_tokens = act({int64_t(h4) * w4, 4}, "logits_tokens", kF32);
        allocate_scratch();
        StageBuffers s1 = make_stage_buffers(1, h4, w4);
        gpu::GpuTensor x_rgb = act({n1, 64}, "stage1.rgb_out", kF32), x_sn = act({n1, 64}, "stage1.sn_out", kF32);
        // The streams' sum is a view of image_tokens (the same float32 bytes: H*W x 4 = H/4*W/4 x 64),
        // dead once stage 1's second patch embedding has read it.
        const int stages = config.stages;
        gpu::GpuTensor sum = gpu::view_as(image_tokens, {n1, 64});
        gpu::GpuTensor f = config.cross_attention ? act({n1, 64}, "cam.fc", kF32) : gpu::GpuTensor{};
        // Without cross-attention c1 is the RGB stream's output itself.
        c[0] = config.cross_attention ? act({n1, config.dims[0]}, "c1", kF32) : x_rgb;
        // Stage 2's input (cam_fusion writes it also where a 1-stage variant reads it not).
        gpu::GpuTensor stage2_in =
            stages > 1 || config.cross_attention ? act({n1, config.dims[0]}, "stage2.input", kF32) : gpu::GpuTensor{};
        // Each stage's map; an absent stage's is the decoder's 1x1 map of zeros (decoder_inputs.hpp).
        const std::array<DecoderMapSize, 4> maps = decoder_input_sizes(config, width, height);
        for (int i = 1; i < stages; ++i)
            c[i] = act({int64_t(maps[i].h) * maps[i].w, config.dims[i]}, "c" + std::to_string(i + 1));
        gpu::GpuTensor z = scratch_view("fc1", decoder_z_shape());  // stage scratch is dead by then
        gpu::GpuTensor lowres[4];
        for (int i = 1; i < stages; ++i)
            lowres[i] =
                act({int64_t(maps[i].h) * maps[i].w, config.decoder_dim}, "decoder.low" + std::to_string(i + 1));
        if (stages < 4) {  // the absent stages' decoder input: one pixel of zeros (see the file comment)
            gpu::GpuTensor zero = act({1, config.decoder_dim}, "decoder.absent_stage");
            gpu::upload_into(Tensor({1, config.decoder_dim}), zero);
            for (int i = stages; i < 4; ++i) lowres[i] = zero;
        }

        seq = std::make_unique<vk::CommandSequence>(g().ctx, g().pipelines);
        vk::CommandSequence& s = *seq;
        s.begin();
        record_stage(s, 1, rgb, 3, height, width, false, s1, x_rgb);
        s.mark("stage1_rgb");
        record_stage(s, 1, sn, config.second_channels(), height, width, false, s1, x_sn,
                     config.depth_stream ? "patch_embed1_depth" : "");
        s.mark("stage1_sn");
        if (config.cross_attention) {
            gpu::elementwise(s, gpu::Elementwise::Add, x_rgb, &x_sn, sum);
            gpu::linear(s, sum, linear_wt("cam.fc.weight"), &wt("cam.fc.bias"), nullptr, f);
            gpu::cam_fusion(s, x_rgb, x_sn, f, c[0], stage2_in);
        } else if (stages > 1) {  // the streams as they are: c1 = x (above), stage 2 reads x + y
            gpu::elementwise(s, gpu::Elementwise::Add, x_rgb, &x_sn, stage2_in);
        }
        s.mark("fusion");
        const gpu::GpuTensor* prev = &stage2_in;
        for (int st = 2; st <= stages; ++st) {
            const int i = st - 1;
            StageBuffers b = make_stage_buffers(st, maps[i].h, maps[i].w);
            record_stage(s, st, *prev, config.dims[i - 1], maps[i - 1].h, maps[i - 1].w, true, b, c[i]);
            prev = &c[i];
            s.mark("stage" + std::to_string(st));
        }
        // Decoder (folded): z1 = c1 A1^T + a1 at full resolution, l_i = ci Ai^T + ai at each
        // stage's own; then one pass: logits = relu(z1 + up(l2) + up(l3) + up(l4)) pred + bias
        // (decoder_head: z is never stored). Logits padded to 4 columns (texel-friendly);
        // forward() picks the 2 classes out and lays them out as 1 x 2 x h4 x w4.
        gpu::linear(s, c[0], wt("decoder.A1", WeightLayout::Linear), &wt("decoder.a1"), nullptr, z);
        for (int i = 1; i < stages; ++i) {
            const std::string k = std::to_string(i + 1);
            gpu::linear(s, c[i], wt("decoder.A" + k, WeightLayout::Linear), &wt("decoder.a" + k), nullptr, lowres[i]);
        }
        const gpu::GpuTensor* low[3] = {&lowres[1], &lowres[2], &lowres[3]};
        const int low_h[3] = {maps[1].h, maps[2].h, maps[3].h}, low_w[3] = {maps[1].w, maps[2].w, maps[3].w};
        gpu::decoder_head(s, z, h4, w4, low, low_h, low_w, wt("decoder.pred", WeightLayout::DecoderHead),
                          wt("decoder.pred_bias", WeightLayout::DecoderHead), logits_tokens);
        double dec =
            2.0 * n1 * config.dims[0] * config.decoder_dim + 2.0 * n1 * config.decoder_dim * config.num_classes;
        for (int i = 1; i < stages; ++i) dec += 2.0 * maps[i].h * maps[i].w * config.dims[i] * config.decoder_dim;
        flops["decoder"] += dec;
        for (int i = 0; i < stages; ++i) traffic["decoder"] += c[i].bytes() + (i > 0 ? lowres[i].bytes() : 0.0);
        traffic["decoder"] += logits_tokens.bytes();
        traffic["decoder"] += 2.0 * z.bytes();  // z1: written, then read by decoder_head
        s.mark("decoder");
        s.end();
    }
};

GpuNetwork::GpuNetwork(Engine& engine, const StateDict& state, int width, int height, bool profile)
    : GpuNetwork(engine, state, width, height, GpuNetworkOptions{profile, false}) {}

GpuNetwork::GpuNetwork(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options)
    : impl_(std::make_unique<Impl>(engine, state, width, height)) {
    impl_->profile = options.profile;
    if (options.fp16_storage) {
        require(engine_gpu(engine).ctx.supports_uniform_texel_format(VK_FORMAT_R16G16B16A16_SFLOAT),
                "fp16 storage: device '" + engine.device().name + "' cannot read RGBA16F texel buffers");
        impl_->storage = gpu::Storage::F16;
    }
    validate_state_dict(state, impl_->config);
    require(width >= 32 && height >= 32 && width % 32 == 0 && height % 32 == 0,
            "network size " + std::to_string(width) + "x" + std::to_string(height) +
                " is not a multiple of 32 in both dimensions (e.g. 1280x704)");
    // Derived weights, uploaded before recording: the folded decoder and attention blocks.
    FoldedDecoder fd = fold_decoder(state, impl_->config);
    {
        const gpu::DecoderHeadWeights head =
            gpu::decoder_head_weight_layout(state.tensors.at("head.linear_pred.weight"),
                                            state.tensors.at("head.linear_pred.bias"));
        impl_->upload_weight("decoder.pred", head.pred, WeightLayout::DecoderHead);
        impl_->upload_weight("decoder.pred_bias", head.pred_bias, WeightLayout::DecoderHead);
    }
    for (int i = 0; i < impl_->config.stages; ++i) {
        const std::string k = std::to_string(i + 1);
        impl_->upload_weight("decoder.A" + k, gpu::linear_weight_layout(fd.weight[i]), WeightLayout::Linear);
        impl_->upload_weight("decoder.a" + k, fd.bias[i], WeightLayout::AsStored);
    }
    for (int stage = 1; stage <= 4; ++stage) {
        if (!attention_foldable(impl_->config, stage)) continue;
        for (int j = 0; j < impl_->config.depths[stage - 1]; ++j) {
            const std::string p = "block" + std::to_string(stage) + "." + std::to_string(j) + ".";
            auto [w, b] = fold_attention(state, p, impl_->config.dims[stage - 1]);
            impl_->upload_weight(p + "attn.kvfold.weight", gpu::linear_weight_layout(w), WeightLayout::Linear);
            impl_->upload_weight(p + "attn.kvfold.bias", b, WeightLayout::AsStored);
        }
    }
    // Every other checkpoint entry is uploaded when the recording's ops name it, in their layout.
    impl_->record();
    for (const auto& entry : state.tensors) {
        const std::string& name = entry.first;
        const bool folded = name.rfind("head.linear_c", 0) == 0 || name.rfind("head.linear_fuse", 0) == 0 ||
                            name.rfind("head.linear_pred", 0) == 0 || folded_away(impl_->config, name);
        require(is_ignored_entry(name) || folded || impl_->consumed.count(name),
                "GPU network: checkpoint entry '" + name + "' is read by no op (wiring error)");
    }
}

GpuNetwork::~GpuNetwork() = default;
const NetConfig& GpuNetwork::config() const { return impl_->config; }
const ModelInfo& GpuNetwork::info() const { return impl_->info; }
int GpuNetwork::width() const { return impl_->width; }
int GpuNetwork::height() const { return impl_->height; }
bool GpuNetwork::fp16_storage() const { return impl_->storage == gpu::Storage::F16; }
uint64_t GpuNetwork::device_bytes() const { return impl_->bytes; }

Tensor GpuNetwork::forward(const Tensor& rgb, const Tensor& sn, NetFeatures* features) {
    check_network_inputs(rgb, sn, impl_->config.second_channels());
    require(rgb.shape[2] == impl_->height && rgb.shape[3] == impl_->width,
            "GPU network was recorded for " + std::to_string(impl_->width) + "x" + std::to_string(impl_->height) +
                ", got input " + rgb.shape_str());
    gpu::upload_into(rgb, impl_->rgb);
    gpu::upload_into(sn, impl_->sn);
    impl_->seq->submit_and_wait();
    if (features) {
        const int h4 = impl_->height / 4, w4 = impl_->width / 4;
        for (int i = 0; i < impl_->config.stages; ++i) {
            (*features)["c" + std::to_string(i + 1)] = ref::tokens_to_chw(gpu::download(impl_->c[i]), h4 >> i, w4 >> i);
        }
    }
    Tensor tokens = gpu::download(impl_->logits_tokens);
    const int h4 = impl_->height / 4, w4 = impl_->width / 4, classes = impl_->config.num_classes;
    Tensor logits({1, classes, h4, w4});
    for (int c = 0; c < classes; ++c)
        for (int64_t p = 0; p < int64_t(h4) * w4; ++p) logits.data[c * int64_t(h4) * w4 + p] = tokens.data[p * 4 + c];
    return logits;
}

std::map<std::string, double> GpuNetwork::op_flops() const { return impl_->flops; }
std::map<std::string, double> GpuNetwork::op_bytes() const { return impl_->traffic; }

std::vector<StageTime> GpuNetwork::stage_times() const {
    std::vector<StageTime> out;
    for (auto& [label, ms] : impl_->seq->stage_times_ms()) out.push_back({label, ms});
    return out;
}

}  // namespace offnet
