// Every foundation op: GPU shader vs CPU reference on random inputs over a grid of shapes.
// Tolerances are per op: named entries of core/tolerances.hpp, with their reasons. Validation layers are on (test
// main).
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "host/ops/gpu_ops.hpp"
#include "reference/ops/ref_ops.hpp"
#include "support/compare_op.hpp"

using namespace offnet;
using offnet::test::compare_op;
using offnet::test::name_of;
using offnet::test::seed_of;
using offnet::test::Inputs;
using offnet::test::run_gpu;
using offnet::test::Tolerance;
namespace tolerances = offnet::tolerances;
using GT = std::vector<gpu::GpuTensor>;

TEST(Ops, Linear) {
    const Tolerance& tol = tolerances::kLinear;  // core/tolerances.hpp says why
    for (auto [m, k, n] : std::vector<std::array<int64_t, 3>>{
             {1, 1, 1},
             {1, 7, 3},
             {7, 3, 5},
             {17, 13, 11},
             {64, 64, 64},
             {65, 17, 130},
             {131, 97, 63},
             {1000, 64, 256},
             // K and N multiples of 4 take gemm_vec4: odd M, N not a multiple of its 8-column block
             {1, 4, 4},
             {3, 8, 12},
             {9, 20, 4},
             {37, 64, 36},
             {131, 320, 1280},
             {1031, 128, 20}}) {
        for (int variant = 0; variant < 3; ++variant) {
            bool with_bias = variant >= 1, with_res = variant == 2, relu = variant == 2;
            uint32_t s = seed_of({m, k, n, variant});
            Inputs in{random_tensor({m, k}, s), random_tensor({n, k}, s + 1), random_tensor({n}, s + 2),
                      random_tensor({m, n}, s + 3)};
            compare_op(
                name_of("linear", {m, k, n, variant}), in,
                [&](const Inputs& x) {
                    return ref::linear(x[0], x[1], with_bias ? &x[2] : nullptr, with_res ? &x[3] : nullptr, relu);
                },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {m, n}, "y");
                    auto wt = gpu::upload(g, gpu::linear_weight_layout(in[1]), "wt");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        gpu::linear(q, x[0], wt, with_bias ? &x[2] : nullptr, with_res ? &x[3] : nullptr, y, relu);
                    });
                },
                tol);
        }
    }
}

TEST(Ops, LayerNorm) {
    const Tolerance& tol = tolerances::kLayerNorm;  // core/tolerances.hpp says why
    for (auto [rows, c] :
         std::vector<std::array<int64_t, 2>>{{1, 1}, {1, 2}, {3, 5}, {37, 64}, {129, 320}, {5, 1031}}) {
        for (float eps : {1e-5f, 1e-6f}) {
            uint32_t s = seed_of({rows, c});
            Inputs in{random_tensor({rows, c}, s, -3, 5), random_tensor({c}, s + 1), random_tensor({c}, s + 2)};
            compare_op(
                name_of("layernorm", {rows, c}), in,
                [&](const Inputs& x) { return ref::layernorm(x[0], x[1], x[2], eps); },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {rows, c}, "y");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) { gpu::layernorm(q, x[0], x[1], x[2], eps, y); });
                },
                tol);
        }
    }
}

TEST(Ops, Elementwise) {
    const Tolerance& exact = tolerances::kExact;
    const Tolerance& sigmoid_tol = tolerances::kSigmoid;
    const Tolerance& gelu_tol = tolerances::kGelu;
    struct Case {
        gpu::Elementwise op;
        Tensor (*binary)(const Tensor&, const Tensor&);
        Tensor (*unary)(const Tensor&);
        const char* name;
        Tolerance tol;
    };
    const Case cases[] = {{gpu::Elementwise::Add, ref::add, nullptr, "add", exact},
                          {gpu::Elementwise::Mul, ref::mul, nullptr, "mul", exact},
                          {gpu::Elementwise::Sigmoid, nullptr, ref::sigmoid, "sigmoid", sigmoid_tol},
                          {gpu::Elementwise::Gelu, nullptr, ref::gelu, "gelu", gelu_tol},
                          {gpu::Elementwise::Relu, nullptr, ref::relu, "relu", exact}};
    for (const auto& cs : cases) {
        for (int64_t n : {1, 2, 255, 256, 257, 100003}) {
            uint32_t s = seed_of({n});
            Inputs in{random_tensor({n}, s, -6, 6), random_tensor({n}, s + 1, -6, 6)};
            compare_op(
                name_of(cs.name, {n}), in,
                [&](const Inputs& x) { return cs.binary ? cs.binary(x[0], x[1]) : cs.unary(x[0]); },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {n}, "y");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) { gpu::elementwise(q, cs.op, x[0], &x[1], y); });
                },
                cs.tol);
        }
    }
}

TEST(Ops, Softmax) {
    const Tolerance& tol = tolerances::kSoftmax;  // core/tolerances.hpp says why
    for (auto [rows, c] : std::vector<std::array<int64_t, 2>>{{1, 1}, {1, 2}, {7, 13}, {65, 880}, {3, 4099}}) {
        uint32_t s = seed_of({rows, c});
        Inputs in{random_tensor({rows, c}, s, -10, 10)};
        compare_op(
            name_of("softmax", {rows, c}), in, [&](const Inputs& x) { return ref::softmax(x[0]); },
            [&](gpu::Gpu& g, const GT& x) {
                auto y = gpu::empty(g, {rows, c}, "y");
                return run_gpu(g, y, [&](vk::CommandSequence& q) { gpu::softmax(q, x[0], y); });
            },
            tol);
    }
}

TEST(Ops, Conv2d) {
    const Tolerance& tol = tolerances::kConv2dDirect;  // core/tolerances.hpp says why
    struct Case {
        int cin, h, w, cout, k, stride, pad, groups;
    };
    const Case cases[] = {{1, 1, 1, 1, 1, 1, 0, 1},    {3, 13, 11, 5, 7, 4, 3, 1},  {3, 32, 48, 8, 7, 4, 3, 1},
                          {6, 9, 7, 4, 3, 2, 1, 1},    {8, 17, 19, 8, 3, 1, 1, 8},  {16, 16, 24, 16, 8, 8, 0, 1},
                          {12, 10, 10, 6, 3, 2, 1, 3}, {64, 11, 13, 32, 3, 2, 1, 1}};
    for (const auto& c : cases) {
        for (int layout = 0; layout < 2; ++layout) {  // 0: CHW in/out, 1: tokens in/out (+ GELU)
            uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.k, c.groups, layout});
            Inputs in{random_tensor({1, c.cin, c.h, c.w}, s),
                      random_tensor({c.cout, c.cin / c.groups, c.k, c.k}, s + 1), random_tensor({c.cout}, s + 2)};
            gpu::Conv2dShape shape{c.cin, c.h, c.w, c.cout, c.k, c.k, c.stride, c.stride, c.pad, c.pad, c.groups};
            shape.input_hwc = shape.output_hwc = shape.gelu = layout == 1;
            const int oh = shape.out_h(), ow = shape.out_w();
            compare_op(
                name_of("conv2d", {c.cin, c.h, c.w, c.cout, c.k, c.stride, c.groups, layout}), in,
                [&](const Inputs& x) {
                    Tensor y = ref::conv2d(x[0], x[1], &x[2], {c.stride, c.stride, c.pad, c.pad, c.groups});
                    return layout == 1 ? ref::chw_to_tokens(ref::gelu(y)) : y;
                },
                [&](gpu::Gpu& g, const GT& x) {
                    // tokens [OH*OW, Cout] or [1, Cout, OH, OW]: the comparison checks the shape too
                    auto y = layout == 1 ? gpu::empty(g, {int64_t(oh) * ow, c.cout}, "y")
                                         : gpu::empty(g, {1, c.cout, oh, ow}, "y");
                    gpu::GpuTensor input = x[0];
                    if (layout == 1) input = gpu::upload(g, ref::chw_to_tokens(in[0]), "tokens");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) { gpu::conv2d(q, shape, input, x[1], &x[2], y); });
                },
                tol);
        }
    }
}

TEST(Ops, Conv2dGemm) {
    const Tolerance& tol = tolerances::kGemm;  // core/tolerances.hpp says why
    struct Case {
        int cin, h, w, cout, k, stride, pad;
    };
    const Case cases[] = {{4, 1, 1, 4, 1, 1, 0},      {4, 9, 7, 8, 3, 2, 1},     {8, 16, 24, 8, 8, 8, 0},
                          {64, 11, 13, 128, 3, 2, 1}, {12, 10, 10, 20, 2, 2, 0}, {16, 5, 9, 36, 4, 4, 0},
                          {128, 7, 5, 12, 3, 2, 1}};
    for (const auto& c : cases) {
        uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.k, c.stride});
        Inputs in{random_tensor({1, c.cin, c.h, c.w}, s), random_tensor({c.cout, c.cin, c.k, c.k}, s + 1),
                  random_tensor({c.cout}, s + 2)};
        gpu::Conv2dShape shape{c.cin, c.h, c.w, c.cout, c.k, c.k, c.stride, c.stride, c.pad, c.pad, 1};
        shape.input_hwc = shape.output_hwc = true;
        ASSERT_TRUE(gpu::conv2d_gemm_supported(shape));
        compare_op(
            name_of("conv2d_gemm", {c.cin, c.h, c.w, c.cout, c.k, c.stride}), in,
            [&](const Inputs& x) {
                return ref::chw_to_tokens(ref::conv2d(x[0], x[1], &x[2], {c.stride, c.stride, c.pad, c.pad, 1}));
            },
            [&](gpu::Gpu& g, const GT& x) {
                auto y = gpu::empty(g, {int64_t(shape.out_h()) * shape.out_w(), c.cout}, "y");
                auto tokens = gpu::upload(g, ref::chw_to_tokens(in[0]), "tokens");
                auto wg = gpu::upload(g, gpu::conv2d_gemm_weight_layout(in[1]), "w_gemm");
                return run_gpu(g, y, [&](vk::CommandSequence& q) { gpu::conv2d_gemm(q, shape, tokens, wg, x[2], y); });
            },
            tol);
    }
}

// Every register block shaders/variants.txt builds for gemm_vec4 (linear and implicit-GEMM
// conv), forced through the sequence's KernelTuning: the dispatcher picks per shape, so without
// this a block the current shapes never pick would go untested. Each case asserts that the forced
// variant is the one that ran. Same tolerances as Linear/Conv2dGemm.
TEST(Ops, GemmEveryRegisterBlock) {
    const Tolerance& tol = tolerances::kGemm;  // core/tolerances.hpp says why
    // On a compact-form device (host/gpu_tensor.hpp) the 16-row blocks are not forced:
    // SwiftShader's compiler fails on the 16-row implicit-GEMM conv.
    const bool compact = gpu::compact_register_blocks(test::test_gpu().ctx.tuning(), test::test_gpu().ctx.info());
    for (const char* block : {"8x2", "4x4", "8x4", "16x2", "16x4"}) {
        if (compact && block[0] == '1') continue;
        KernelTuning tuning;
        ASSERT_EQ(std::sscanf(block, "%ux%u", &tuning.gemm_block_rows, &tuning.gemm_block_col4), 2);
        const std::string suffix = std::string(block) == "8x2" ? ""
                                                               : "_r" + std::to_string(tuning.gemm_block_rows) + "c" +
                                                                     std::to_string(tuning.gemm_block_col4);
        // Records the op with the block forced and checks that exactly that variant ran: at 16 x 4
        // the paired-store form (gemm_vec4.comp, PAIR_STORE) where the device has shaderInt64 and
        // the output has an even number of texel columns (the shapes below have both kinds).
        auto forced = [&](vk::CommandSequence& q, const std::string& variant, int64_t n,
                          const std::function<void()>& op) {
            q.set_tuning(tuning);
            op();
            const bool pair = std::string(block) == "16x4" && q.context().info().int64 && (n / 4) % 2 == 0;
            const std::string expected = variant + suffix + (pair ? "_pair" : "");
            EXPECT_TRUE(q.dispatched_variant(expected))
                << "forced " << expected << ", dispatched: " << q.dispatched_variants_str();
        };
        for (auto [m, k, n] :
             std::vector<std::array<int64_t, 3>>{{1, 4, 4}, {37, 64, 36}, {131, 1024, 20}, {19, 12, 68}, {21, 8, 40}}) {
            uint32_t s = seed_of({m, k, n});
            Inputs in{random_tensor({m, k}, s), random_tensor({n, k}, s + 1), random_tensor({n}, s + 2),
                      random_tensor({m, n}, s + 3)};
            compare_op(
                name_of((std::string("linear_block") + block).c_str(), {m, k, n}), in,
                [&](const Inputs& x) { return ref::linear(x[0], x[1], &x[2], &x[3], true); },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {m, n}, "y");
                    auto wt = gpu::upload(g, gpu::linear_weight_layout(in[1]), "wt");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        forced(q, "gemm_vec4", n, [&] { gpu::linear(q, x[0], wt, &x[2], &x[3], y, true); });
                    });
                },
                tol);
        }
        // patch_embed1-like (4 channels, 7x7 stride 4) and a 3x3 stride-2 conv with odd sizes.
        for (auto [cin, h, w, cout, kk, stride, pad] :
             std::vector<std::array<int, 7>>{{4, 23, 17, 8, 7, 4, 3}, {8, 9, 11, 12, 3, 2, 1}}) {
            uint32_t s = seed_of({cin, h, w, cout, kk});
            Inputs in{random_tensor({1, cin, h, w}, s), random_tensor({cout, cin, kk, kk}, s + 1),
                      random_tensor({cout}, s + 2)};
            gpu::Conv2dShape shape{cin, h, w, cout, kk, kk, stride, stride, pad, pad, 1};
            shape.input_hwc = shape.output_hwc = true;
            compare_op(
                name_of((std::string("conv2d_gemm_block") + block).c_str(), {cin, h, w, cout, kk}), in,
                [&](const Inputs& x) {
                    return ref::chw_to_tokens(ref::conv2d(x[0], x[1], &x[2], {stride, stride, pad, pad, 1}));
                },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {int64_t(shape.out_h()) * shape.out_w(), cout}, "y");
                    auto tokens = gpu::upload(g, ref::chw_to_tokens(in[0]), "tokens");
                    auto wg = gpu::upload(g, gpu::conv2d_gemm_weight_layout(in[1]), "w_gemm");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        forced(q, "conv2d_vec4", cout, [&] { gpu::conv2d_gemm(q, shape, tokens, wg, x[2], y); });
                    });
                },
                tol);
        }
    }
}

// The GEMM formulation probes of bench --ops (KernelTuning::gemm_formulation): the old mul+add
// inner product and, on lavapipe (whose subgroup size is fixed), A broadcast across the subgroup,
// at both blocks they are built for. Shapes with few column blocks leave subgroup lanes idle
// (clamped columns, no stores), which the broadcast variant must survive. Same tolerance as Linear.
TEST(Ops, GemmFormulationProbes) {
    const Tolerance& tol = tolerances::kGemm;  // core/tolerances.hpp says why
    const DeviceInfo& device = test::test_gpu().ctx.info();
    std::vector<std::string> formulations = {"mul-add"};
    const uint32_t sg = device.subgroup_size;
    if (device.driver_name == "llvmpipe" && (sg == 4 || sg == 8 || sg == 16)) formulations.push_back("subgroup-a");
    for (const std::string& formulation : formulations) {
        for (const uint32_t col4 : {2u, 4u}) {
            KernelTuning tuning;
            tuning.gemm_block_rows = 16;
            tuning.gemm_block_col4 = col4;
            tuning.gemm_formulation = formulation;
            const std::string variant =
                "gemm_vec4_r16c" + std::to_string(col4) +
                (formulation == "mul-add" ? std::string("_muladd") : "_sg" + std::to_string(sg));
            for (auto [m, k, n] : std::vector<std::array<int64_t, 3>>{
                     {1, 4, 4}, {37, 64, 36}, {131, 1024, 20}, {19, 12, 68}, {45, 64, 256}}) {
                uint32_t s = seed_of({m, k, n});
                Inputs in{random_tensor({m, k}, s), random_tensor({n, k}, s + 1), random_tensor({n}, s + 2),
                          random_tensor({m, n}, s + 3)};
                compare_op(
                    name_of(("linear_" + formulation + "_16x" + std::to_string(col4)).c_str(), {m, k, n}), in,
                    [&](const Inputs& x) { return ref::linear(x[0], x[1], &x[2], &x[3], true); },
                    [&](gpu::Gpu& g, const GT& x) {
                        auto y = gpu::empty(g, {m, n}, "y");
                        auto wt = gpu::upload(g, gpu::linear_weight_layout(in[1]), "wt");
                        return run_gpu(g, y, [&](vk::CommandSequence& q) {
                            q.set_tuning(tuning);
                            gpu::linear(q, x[0], wt, &x[2], &x[3], y, true);
                            EXPECT_TRUE(q.dispatched_variant(variant))
                                << "forced " << variant << ", dispatched: " << q.dispatched_variants_str();
                        });
                    },
                    tol);
            }
        }
    }
    // Refused, with the reason: a probe on a conv, and on a block it is not built for.
    KernelTuning bad;
    bad.gemm_block_rows = 8;
    bad.gemm_block_col4 = 2;
    bad.gemm_formulation = "mul-add";
    EXPECT_THROW(
        {
            try {
                gpu::Gpu& g = test::test_gpu();
                auto a = gpu::upload(g, random_tensor({4, 4}, 1), "a");
                auto w = gpu::upload(g, random_tensor({4, 4}, 2), "w");
                auto y = gpu::empty(g, {4, 4}, "y");
                gpu::run_now(g, [&](vk::CommandSequence& q) {
                    q.set_tuning(bad);
                    gpu::linear(q, a, w, nullptr, nullptr, y);
                });
            } catch (const Error& e) {
                EXPECT_NE(std::string(e.what()).find("16x2 and 16x4 blocks only"), std::string::npos) << e.what();
                throw;
            }
        },
        Error);
}

TEST(Ops, DwConvVec4) {
    const Tolerance& tol = tolerances::kDwconv;  // core/tolerances.hpp says why
    for (auto [c, h, w, k] : std::vector<std::array<int, 4>>{
             {4, 1, 1, 3}, {8, 5, 7, 3}, {256, 11, 13, 3}, {4, 8, 8, 3}, {8, 6, 9, 3}, {12, 9, 4, 5}, {4, 3, 3, 1}}) {
        for (bool gelu : {false, true}) {
            uint32_t s = seed_of({c, h, w, k, gelu});
            Inputs in{random_tensor({1, c, h, w}, s), random_tensor({c, 1, k, k}, s + 1), random_tensor({c}, s + 2)};
            compare_op(
                name_of("dwconv_vec4", {c, h, w, k, gelu}), in,
                [&](const Inputs& x) {
                    Tensor y = ref::conv2d(x[0], x[1], &x[2], {1, 1, k / 2, k / 2, c});
                    return ref::chw_to_tokens(gelu ? ref::gelu(y) : y);
                },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {int64_t(h) * w, c}, "y");
                    auto tokens = gpu::upload(g, ref::chw_to_tokens(in[0]), "tokens");
                    auto taps = gpu::upload(g, gpu::dwconv_vec4_weight_layout(in[1]), "taps");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        gpu::dwconv_vec4(q, {c, h, w, k, gelu}, tokens, taps, x[2], y);
                        // 3x3 takes the 4x4-pixel tiles (two channel groups each, paired
                        // stores, where C % 8 == 0 and the device has shaderInt64), other
                        // sizes the strips.
                        const bool pair = c % 8 == 0 && q.context().info().int64;
                        const std::string want = k != 3 ? "dwconv_vec4"
                                                 : pair ? "dwconv_vec4_t4_pair"
                                                        : "dwconv_vec4_t4";
                        EXPECT_TRUE(q.dispatched_variant(want)) << "dispatched: " << q.dispatched_variants_str();
                    });
                },
                tol);
        }
    }
}

TEST(Ops, ResizeBilinear) {
    const Tolerance& tol = tolerances::kResize;  // core/tolerances.hpp says why
    for (auto [c, h, w, oh, ow] : std::vector<std::array<int, 5>>{{1, 1, 1, 1, 1},
                                                                  {1, 1, 1, 3, 5},
                                                                  {2, 5, 7, 10, 14},
                                                                  {3, 22, 40, 176, 320},
                                                                  {4, 9, 13, 4, 5},
                                                                  {5, 7, 3, 7, 3}}) {
        for (int mode = 0; mode < 4; ++mode) {  // 0 CHW, 1 tokens, 2 tokens + accumulate, 3 + ReLU
            uint32_t s = seed_of({c, h, w, oh, ow, mode});
            Inputs in{random_tensor({1, c, h, w}, s), random_tensor({1, c, oh, ow}, s + 1)};
            compare_op(
                name_of("resize", {c, h, w, oh, ow, mode}), in,
                [&](const Inputs& x) {
                    Tensor y = ref::resize_bilinear(x[0], oh, ow);
                    if (mode == 0) return y;
                    Tensor t = ref::chw_to_tokens(y);
                    if (mode >= 2) t = ref::add(t, ref::chw_to_tokens(x[1]));
                    return mode == 3 ? ref::relu(t) : t;
                },
                [&](gpu::Gpu& g, const GT& x) {
                    gpu::GpuTensor input = mode == 0 ? x[0] : gpu::upload(g, ref::chw_to_tokens(in[0]), "tokens");
                    gpu::GpuTensor y = mode >= 2   ? gpu::upload(g, ref::chw_to_tokens(in[1]), "acc")
                                       : mode == 1 ? gpu::empty(g, {int64_t(oh) * ow, c}, "y")
                                                   : gpu::empty(g, {1, c, oh, ow}, "y");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        gpu::resize_bilinear(q, {c, h, w, oh, ow, mode != 0, mode >= 2, mode == 3}, input, y);
                    });
                },
                tol);
        }
    }
}

TEST(Ops, DecoderHead) {
    const Tolerance& tol = tolerances::kDecoderHead;  // core/tolerances.hpp says why
    struct Case {
        int h, w, c, lh[3], lw[3];
    };
    // The decoder's shape (maps at 1/2, 1/4, 1/8), odd sizes, and a map larger than the output.
    const Case cases[] = {{8, 12, 8, {4, 2, 1}, {6, 3, 2}},
                          {11, 7, 12, {5, 3, 2}, {3, 2, 1}},
                          {5, 6, 4, {7, 1, 5}, {9, 1, 3}},
                          {22, 40, 256, {11, 6, 3}, {20, 10, 5}}};
    for (const auto& cs : cases) {
        uint32_t s = seed_of({cs.h, cs.w, cs.c});
        const int64_t n = int64_t(cs.h) * cs.w;
        Inputs in{random_tensor({n, cs.c}, s, -2, 2),
                  random_tensor({int64_t(cs.lh[0]) * cs.lw[0], cs.c}, s + 1, -2, 2),
                  random_tensor({int64_t(cs.lh[1]) * cs.lw[1], cs.c}, s + 2, -2, 2),
                  random_tensor({int64_t(cs.lh[2]) * cs.lw[2], cs.c}, s + 3, -2, 2),
                  random_tensor({cs.c, 4}, s + 4),
                  random_tensor({4}, s + 5)};
        compare_op(
            name_of("decoder_head", {cs.h, cs.w, cs.c}), in,
            [&](const Inputs& x) {
                const Tensor* low[3] = {&x[1], &x[2], &x[3]};
                return ref::decoder_head(x[0], cs.h, cs.w, low, cs.lh, cs.lw, x[4], x[5]);
            },
            [&](gpu::Gpu& g, const GT& x) {
                auto y = gpu::empty(g, {n, 4}, "logits");
                const gpu::GpuTensor* low[3] = {&x[1], &x[2], &x[3]};
                return run_gpu(g, y, [&](vk::CommandSequence& q) {
                    gpu::decoder_head(q, x[0], cs.h, cs.w, low, cs.lh, cs.lw, x[4], x[5], y);
                });
            },
            tol);
    }
}

TEST(Ops, Attention) {
    const Tolerance& tol = tolerances::kAttention;  // core/tolerances.hpp says why
    // Every shader the dispatcher can pick: default (attention_d64 with 8 rows for head dim 64 at
    // these sizes, the generic one with 4 otherwise), then 4 and 16 query rows forced
    // (attention_d64_q4, attention_d64_q16: head dim 64 only) and 3 (generic, 3 rows, for the
    // non-64 head dims), and 1 (attention_d64_q1, the compact form other drivers than lavapipe
    // take by default); each case asserts the variant that ran. On a compact-form device the 4-
    // and 16-row forms are not forced: SwiftShader's compiler fails on them (host/ops/attention.cpp).
    const bool compact = gpu::compact_register_blocks(test::test_gpu().ctx.tuning(), test::test_gpu().ctx.info());
    for (const char* queries : {static_cast<const char*>(nullptr), "1", "4", "16", "3"}) {
        const bool large_form = queries && (std::string(queries) == "4" || std::string(queries) == "16");
        for (auto [n, m, c, heads] : std::vector<std::array<int64_t, 4>>{{1, 1, 4, 1},
                                                                         {1, 1, 64, 1},
                                                                         {5, 3, 8, 2},
                                                                         {65, 33, 64, 1},
                                                                         {130, 31, 128, 2},
                                                                         {97, 70, 320, 5},
                                                                         {64, 64, 512, 8},
                                                                         {3, 17, 12, 1},
                                                                         {200, 881, 64, 1}}) {
            if (queries && std::string(queries) == "16" && c / heads != 64) continue;  // head dim 64 only
            if (queries && std::string(queries) == "3" && c / heads == 64) continue;   // not built at 64
            if (compact && large_form && c / heads == 64) continue;
            uint32_t s = seed_of({n, m, c, heads});
            Inputs in{random_tensor({n, c}, s, -2, 2), random_tensor({m, 2 * c}, s + 1, -2, 2)};
            compare_op(
                name_of("attention", {n, m, c, heads, queries ? std::atoi(queries) : 0}), in,
                [&](const Inputs& x) {
                    const auto [k, v] = ref::split_kv(x[1]);
                    return ref::attention(x[0], k, v, static_cast<int>(heads));
                },
                [&](gpu::Gpu& g, const GT& x) {
                    auto y = gpu::empty(g, {n, c}, "y");
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        KernelTuning tuning;
                        tuning.attention_queries = queries ? uint32_t(std::atoi(queries)) : 0;
                        q.set_tuning(tuning);
                        gpu::attention(q, x[0], x[1], static_cast<int>(heads), y);
                        const bool d64 = c / heads == 64;
                        const std::string forced = queries ? queries : compact ? "1" : "8";
                        const std::string want = !d64            ? "attention"
                                                 : forced == "8" ? "attention_d64"
                                                                 : "attention_d64_q" + forced;
                        EXPECT_TRUE(q.dispatched_variant(want))
                            << "expected " << want << ", dispatched: " << q.dispatched_variants_str();
                    });
                },
                tol);
        }
    }
}

TEST(Ops, AttentionFolded) {
    const Tolerance& tol = tolerances::kAttention;  // core/tolerances.hpp says why
    // The default 8 query rows at these sizes; the last case again with 16 (stage 1's form at
    // full size), the partial block of queries included. A compact-form device takes 1 row by
    // default and is not forced to 16 (host/ops/attention.cpp).
    const bool compact = gpu::compact_register_blocks(test::test_gpu().ctx.tuning(), test::test_gpu().ctx.info());
    for (auto [n, m, queries] :
         std::vector<std::array<int64_t, 3>>{{1, 1, 0}, {9, 7, 0}, {65, 33, 0}, {200, 881, 0}, {203, 881, 16}}) {
        if (compact && queries == 16) continue;
        const int64_t c = 64;
        uint32_t s = seed_of({n, m, 99});
        Inputs in{random_tensor({n, c}, s, -1, 1), random_tensor({m, 2 * c + 4}, s + 1, -2, 2),
                  random_tensor({c}, s + 2), random_tensor({n, c}, s + 3)};
        compare_op(
            name_of("attention_folded", {n, m, queries}), in,
            [&](const Inputs& x) {
                Tensor out({n, c});
                for (int64_t i = 0; i < n; ++i) {
                    std::vector<double> score(m);
                    double mx = -1e300, sum = 0;
                    for (int64_t j = 0; j < m; ++j) {
                        double d = x[1].data[j * (2 * c + 4) + 2 * c];
                        for (int64_t k = 0; k < c; ++k)
                            d += double(x[0].data[i * c + k]) * x[1].data[j * (2 * c + 4) + k];
                        score[j] = d;
                        mx = std::max(mx, d);
                    }
                    for (auto& v : score) sum += (v = std::exp(v - mx));
                    for (int64_t k = 0; k < c; ++k) {
                        double o = 0;
                        for (int64_t j = 0; j < m; ++j) o += score[j] / sum * x[1].data[j * (2 * c + 4) + c + k];
                        out.data[i * c + k] = static_cast<float>(o + x[2].data[k] + x[3].data[i * c + k]);
                    }
                }
                return out;
            },
            [&](gpu::Gpu& g, const GT& x) {
                auto y = gpu::empty(g, {n, c}, "y");
                gpu::AttentionFolded folded{x[2], x[3]};
                return run_gpu(g, y, [&](vk::CommandSequence& q) {
                    KernelTuning tuning;
                    tuning.attention_queries = static_cast<uint32_t>(queries);
                    q.set_tuning(tuning);
                    gpu::attention(q, x[0], x[1], 1, y, &folded);
                    const std::string want = queries == 16 ? "attention_d64_q16"
                                             : compact     ? "attention_d64_q1"
                                                           : "attention_d64";
                    EXPECT_TRUE(q.dispatched_variant(want)) << "dispatched: " << q.dispatched_variants_str();
                });
            },
            tol);
    }
}

TEST(Ops, RejectsBadShapes) {
    gpu::Gpu& g = test::test_gpu();
    auto x = gpu::empty(g, {4, 3}, "x");
    auto w = gpu::empty(g, {4, 5}, "w");
    auto y = gpu::empty(g, {4, 5}, "y");
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    try {
        gpu::linear(seq, x, w, nullptr, nullptr, y);
        FAIL() << "expected an error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("does not end in K"), std::string::npos) << e.what();
    }
    auto kv = gpu::empty(g, {4, 7}, "kv");
    EXPECT_THROW(gpu::attention(seq, x, kv, 1, x), Error);
    seq.end();
}
