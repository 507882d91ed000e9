// fp16 storage (GpuNetworkOptions::fp16_storage): the host's binary16 conversion, every "_f16"
// shader variant against the CPU reference, the dispatch checks that keep fp16 tensors away from
// float32-only shaders, and the network's memory. The network's parity with PyTorch under fp16
// storage is in tests/test_network.cpp (NetworkParity.B2SmallGpuFp16Storage).
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "core/half_float.hpp"
#include "host/ops/gpu_ops.hpp"
#include "offnet/error.hpp"
#include "offnet/network.hpp"
#include "params/maxpool2d.h"
#include "reference/ops/ref_ops.hpp"
#include "support/compare_op.hpp"
#include "support/golden.hpp"

using namespace offnet;
using gpu::float_to_half;
using gpu::half_to_float;
using gpu::Storage;
using offnet::test::Inputs;
using offnet::test::Tolerance;

namespace {

uint32_t bits_of(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

gpu::GpuTensor up16(gpu::Gpu& g, const Tensor& t, const std::string& name, std::vector<gpu::GpuTensor>& keep) {
    keep.push_back(gpu::upload(g, t, name, Storage::F16));
    return keep.back();
}

}  // namespace

TEST(HalfFloat, KnownEncodings) {
    // IEEE 754 binary16 encodings (the standard's, not this code's).
    EXPECT_EQ(float_to_half(1.0f), 0x3C00u);
    EXPECT_EQ(float_to_half(-2.0f), 0xC000u);
    EXPECT_EQ(float_to_half(65504.0f), 0x7BFFu);               // largest finite
    EXPECT_EQ(float_to_half(65520.0f), 0x7C00u);               // rounds past it: +inf
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -14)), 0x0400u);  // smallest normal
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -24)), 0x0001u);  // smallest subnormal
    EXPECT_EQ(float_to_half(std::ldexp(1.0f, -25)), 0x0000u);  // half of it: tie to even (0)
    EXPECT_EQ(float_to_half(std::ldexp(1.5f, -25)), 0x0001u);
    EXPECT_EQ(float_to_half(0.0f), 0x0000u);
    EXPECT_EQ(float_to_half(-0.0f), 0x8000u);
    EXPECT_EQ(float_to_half(INFINITY), 0x7C00u);
    EXPECT_TRUE(std::isnan(half_to_float(float_to_half(NAN))));
    // Ties to even: 1 + 2^-11 is halfway between 1 and 1 + 2^-10 (keeps the even 1), and
    // 1 + 3 * 2^-11 halfway between 1 + 2^-10 and 1 + 2^-9 (goes to the even 1 + 2^-9).
    EXPECT_EQ(float_to_half(1.0f + std::ldexp(1.0f, -11)), 0x3C00u);
    EXPECT_EQ(float_to_half(1.0f + 3 * std::ldexp(1.0f, -11)), 0x3C02u);
    EXPECT_EQ(half_to_float(0x3555u), 0.333251953125f);  // 1/3 in binary16
}

TEST(HalfFloat, EveryHalfRoundTripsAndRoundingIsNearest) {
    for (uint32_t h = 0; h < 0x10000u; ++h) {
        const float f = half_to_float(uint16_t(h));
        if (std::isnan(f)) continue;
        ASSERT_EQ(float_to_half(f), h) << "half 0x" << std::hex << h;
        // Just inside the rounding interval of each finite half, on both sides, maps back to it.
        if (std::isinf(f) || (h & 0x7FFFu) == 0x7BFFu || (h & 0x7FFFu) == 0) continue;
        const float up = half_to_float(uint16_t(h + 1)), down = half_to_float(uint16_t(h - 1));
        const float a = f + (up - f) * 0.49f, b = f + (down - f) * 0.49f;
        ASSERT_EQ(float_to_half(a), h) << "0x" << std::hex << h << " + 0.49 ulp (" << bits_of(a) << ")";
        ASSERT_EQ(float_to_half(b), h) << "0x" << std::hex << h << " - 0.49 ulp (" << bits_of(b) << ")";
    }
}

// Each op in both storage kinds through the one op-check harness (support/compare_op.hpp).
TEST(OpStorages, GemmAndConvVariants) {
    // K < 1024 takes the 16x4 block, K >= 1024 the 16x2 one (gemm_vec4_dispatch.cpp); bias,
    // residual and ReLU in the epilogue.
    for (auto [m, k, n] :
         std::vector<std::array<int64_t, 3>>{{1, 4, 4}, {37, 64, 36}, {131, 1024, 20}, {200, 128, 512}}) {
        const uint32_t s = 100 + uint32_t(m + k + n);
        Inputs in{random_tensor({m, k}, s), random_tensor({n, k}, s + 1), random_tensor({n}, s + 2),
                  random_tensor({m, n}, s + 3)};
        test::check_op_storages(
            "linear_" + std::to_string(m) + "x" + std::to_string(k) + "x" + std::to_string(n), in,
            [](const Inputs& x) { return ref::linear(x[0], x[1], &x[2], &x[3], true); },
            [&](test::OpRun& r, const Inputs& x) {
                auto a = r.input(x[0], "a"), wt = r.input(gpu::linear_weight_layout(x[1]), "wt"),
                     b = r.input(x[2], "b"), res = r.input(x[3], "r");
                auto y = r.output({m, n}, "y");
                gpu::linear(r.seq, a, wt, &b, &res, y, true);
                return y;
            },
            offnet::tolerances::kGemm);
    }
    for (auto [cin, h, w, cout, kk, stride, pad] :
         std::vector<std::array<int, 7>>{{4, 23, 17, 8, 7, 4, 3}, {8, 9, 11, 12, 3, 2, 1}}) {
        const uint32_t s = 200 + uint32_t(cin + h + w);
        Inputs in{random_tensor({1, cin, h, w}, s), random_tensor({cout, cin, kk, kk}, s + 1),
                  random_tensor({cout}, s + 2)};
        gpu::Conv2dShape shape{cin, h, w, cout, kk, kk, stride, stride, pad, pad, 1};
        shape.input_hwc = shape.output_hwc = true;
        test::check_op_storages(
            "conv2d_gemm_" + std::to_string(kk), in,
            [&](const Inputs& x) {
                return ref::chw_to_tokens(ref::conv2d(x[0], x[1], &x[2], {stride, stride, pad, pad, 1}));
            },
            [&](test::OpRun& r, const Inputs& x) {
                auto tokens = r.input(ref::chw_to_tokens(x[0]), "tokens");
                auto wg = r.input(gpu::conv2d_gemm_weight_layout(x[1]), "wg"), b = r.input(x[2], "b");
                auto y = r.output({int64_t(shape.out_h()) * shape.out_w(), cout}, "y");
                gpu::conv2d_gemm(r.seq, shape, tokens, wg, b, y);
                return y;
            },
            offnet::tolerances::kGemm);
    }
    // fp16 in, float32 out: the plain variant reads the RGBA16F views.
    gpu::Gpu& g = test::test_gpu();
    const Tensor x = gpu::round_to_half(random_tensor({9, 8}, 7)), w = gpu::round_to_half(random_tensor({12, 8}, 8));
    auto y = gpu::empty(g, {9, 12}, "y32");
    std::vector<gpu::GpuTensor> keep;
    auto x16 = up16(g, x, "x16", keep), w16 = up16(g, gpu::linear_weight_layout(w), "w16", keep);
    gpu::run_now(g, [&](vk::CommandSequence& q) { gpu::linear(q, x16, w16, nullptr, nullptr, y); });
    const Tolerance fp32{1e-5, 1e-5, 1e-12};  // fp32 output: only the fp32 reordering of 8 terms
    EXPECT_CLOSE(gpu::download(y), ref::linear(x, w, nullptr, nullptr, false), fp32);
}

TEST(OpStorages, LayerNormDwConvAndAttentionVariants) {
    for (auto [rows, c] : std::vector<std::array<int64_t, 2>>{{1, 4}, {37, 64}, {129, 320}}) {
        Inputs in{random_tensor({rows, c}, 300 + uint32_t(c), -3, 5), random_tensor({c}, 301), random_tensor({c}, 302)};
        test::check_op_storages(
            "layernorm_" + std::to_string(rows) + "x" + std::to_string(c), in,
            [](const Inputs& x) { return ref::layernorm(x[0], x[1], x[2], 1e-6f); },
            [&](test::OpRun& r, const Inputs& x) {
                auto a = r.input(x[0], "x"), gm = r.input(x[1], "gamma"), bt = r.input(x[2], "beta");
                auto y = r.output({rows, c}, "y");
                gpu::layernorm(r.seq, a, gm, bt, 1e-6f, y);
                return y;
            },
            offnet::tolerances::kLayerNorm);
    }
    for (auto [c, h, w] : std::vector<std::array<int, 3>>{{8, 5, 7}, {256, 11, 13}}) {
        Inputs in{random_tensor({1, c, h, w}, 400 + uint32_t(c)), random_tensor({c, 1, 3, 3}, 401),
                  random_tensor({c}, 402)};
        test::check_op_storages(
            "dwconv_gelu_" + std::to_string(c), in,
            [&](const Inputs& x) {
                return ref::chw_to_tokens(ref::gelu(ref::conv2d(x[0], x[1], &x[2], {1, 1, 1, 1, c})));
            },
            [&](test::OpRun& r, const Inputs& x) {
                auto tokens = r.input(ref::chw_to_tokens(x[0]), "tokens");
                auto taps = r.input(gpu::dwconv_vec4_weight_layout(x[1]), "taps"), b = r.input(x[2], "b");
                auto y = r.output({int64_t(h) * w, c}, "y");
                gpu::dwconv_vec4(r.seq, {c, h, w, 3, true}, tokens, taps, b, y);
                return y;
            },
            offnet::tolerances::kDwconv);
    }
    // attention_d64 with 8 query rows and with 4 (variant _q4), or on a compact-form device
    // (host/gpu_tensor.hpp) with its 1 (_q1); two heads of dim 64.
    const bool compact = gpu::compact_register_blocks(test::test_gpu().ctx.tuning(), test::test_gpu().ctx.info());
    for (int queries : compact ? std::vector<int>{1} : std::vector<int>{8, 4}) {
        const int64_t n = 65, m = 33, c = 128;
        Inputs in{random_tensor({n, c}, 500, -2, 2), random_tensor({m, 2 * c}, 501, -2, 2)};
        test::check_op_storages(
            "attention_q" + std::to_string(queries), in,
            [](const Inputs& x) {
                const auto [k, v] = ref::split_kv(x[1]);
                return ref::attention(x[0], k, v, 2);
            },
            [&](test::OpRun& r, const Inputs& x) {
                KernelTuning tuning;
                tuning.attention_queries = queries;
                r.seq.set_tuning(tuning);
                auto qq = r.input(x[0], "q"), kv = r.input(x[1], "kv");
                auto y = r.output({n, c}, "y");
                gpu::attention(r.seq, qq, kv, 2, y);
                EXPECT_TRUE(r.seq.dispatched_variant("attention_d64" +
                                                     (queries == 8 ? std::string() : "_q" + std::to_string(queries)) +
                                                     (r.storage == Storage::F16 ? "_f16" : "")))
                    << "the forced attention variant did not run; dispatched: " << r.seq.dispatched_variants_str();
                return y;
            },
            offnet::tolerances::kAttention);
    }
}

TEST(Fp16Storage, Float32OnlyOpsRejectFp16Tensors) {
    gpu::Gpu& g = test::test_gpu();
    auto expect_error = [](const std::function<void()>& f, const std::string& needle) {
        try {
            f();
            ADD_FAILURE() << "no error (wanted one mentioning '" << needle << "')";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
        }
    };
    auto a16 = gpu::empty(g, {8, 4}, "a16", Storage::F16), a32 = gpu::empty(g, {8, 4}, "a32");
    // elementwise reads and writes float32 storage buffers.
    expect_error(
        [&] {
            gpu::run_now(g,
                         [&](vk::CommandSequence& q) { gpu::elementwise(q, gpu::Elementwise::Add, a16, &a32, a32); });
        },
        "'a16') is stored as fp16");
    // N = 3 (not a multiple of 4) takes the scalar linear shader, which reads its input as a
    // float32 storage buffer.
    auto x16 = gpu::empty(g, {4, 4}, "x16", Storage::F16), w32 = gpu::empty(g, {4, 3}, "w32"),
         y32 = gpu::empty(g, {4, 3}, "y32");
    expect_error(
        [&] { gpu::run_now(g, [&](vk::CommandSequence& q) { gpu::linear(q, x16, w32, nullptr, nullptr, y32); }); },
        "'x16') is stored as fp16");
    // F16 tensors must hold whole 4-value texels.
    expect_error([&] { gpu::empty(g, {3}, "odd", Storage::F16); }, "'odd'");
}

// Whether a pipeline writes packed halves is its description's (PipelineDesc::writes_half, set by
// output_pipeline), not its shader's name: the dispatch checks follow the flag both ways.
TEST(Fp16Storage, WritesHalfIsThePipelinesPropertyNotItsName) {
    gpu::Gpu& g = test::test_gpu();
    auto x32 = gpu::empty(g, {4, 4, 4}, "x32"), y16 = gpu::empty(g, {2, 2, 4}, "y16", Storage::F16),
         y32 = gpu::empty(g, {2, 2, 4}, "y32");
    const params::MaxPool2dParams p{};
    const auto dispatch = [&](const std::string& shader, bool writes_half, const gpu::GpuTensor& y) {
        vk::PipelineDesc desc{shader,
                              {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                              sizeof(p),
                              {}};
        desc.writes_half = writes_half;
        gpu::run_now(g, [&](vk::CommandSequence& q) { q.dispatch(desc, {x32.read(), y.write()}, &p, 1); });
    };
    const auto error_of = [](const std::function<void()>& f) -> std::string {
        try {
            f();
        } catch (const Error& e) {
            return e.what();
        }
        return "";
    };
    // The fp16 variant by name, not marked: refused as a float32 writer of an fp16 buffer.
    EXPECT_NE(error_of([&] { dispatch("maxpool2d_f16", false, y16); }).find("'y16') is stored as fp16"),
              std::string::npos);
    // The float32 variant marked as a half writer: refused a float32 output.
    EXPECT_NE(error_of([&] { dispatch("maxpool2d", true, y32); }).find("'y32') is float32, but the shader writes"),
              std::string::npos);
    const vk::PipelineDesc chosen = gpu::output_pipeline("maxpool2d", y16, {}, 0);
    EXPECT_EQ(chosen.shader, "maxpool2d_f16");
    EXPECT_TRUE(chosen.writes_half);
    EXPECT_FALSE(gpu::output_pipeline("maxpool2d", y32, {}, 0).writes_half);
}

TEST(Fp16Storage, NetworkHoldsAboutHalfTheBytes) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const StateDict state = load_checkpoint(test::net_golden("b1", 96, 64, 0) + "/weights.pth");
    Engine& engine = test::test_engine();
    GpuNetworkOptions fp16;
    fp16.fp16_storage = true;
    GpuNetwork f32_net(engine, state, 96, 64), f16_net(engine, state, 96, 64, fp16);
    EXPECT_FALSE(f32_net.fp16_storage());
    EXPECT_TRUE(f16_net.fp16_storage());
    // Everything but the images, the stage-1 fusion tensors and the logits is fp16.
    const double ratio = double(f16_net.device_bytes()) / double(f32_net.device_bytes());
    std::printf("[fp16] device bytes %.1f MiB vs %.1f MiB (%.2f)\n", f16_net.device_bytes() / 1048576.0,
                f32_net.device_bytes() / 1048576.0, ratio);
    EXPECT_LT(ratio, 0.6);
    EXPECT_GT(ratio, 0.5);
    // Its op byte counts are in the same units (bytes actually stored).
    double b32 = 0, b16 = 0;
    for (auto& [k, v] : f32_net.op_bytes()) b32 += v;
    for (auto& [k, v] : f16_net.op_bytes()) b16 += v;
    EXPECT_LT(b16, 0.65 * b32);
}
