// The CNN ops of SNE-RoadSeg (and FuseNet): implicit-GEMM conv with channel-slice views and the
// residual / ReLU / post-add epilogue, the conv of an x2 align_corners upsampled input, max-pool,
// and the fast CPU conv (im2col + Eigen) against the naive one. GPU vs CPU reference on random
// inputs over shapes with odd sizes, 1-pixel maps and outputs past one storage binding.
// Validation layers are on (test main).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "host/ops/gemm_vec4_dispatch.hpp"
#include "host/ops/gpu_ops.hpp"
#include "model/blocks/device_conv.hpp"
#include "reference/ops/ref_ops.hpp"
#include "support/compare_op.hpp"
#include "support/error_of.hpp"

using namespace offnet;
using offnet::test::compare_op;
using offnet::test::error_of;
using offnet::test::name_of;
using offnet::test::seed_of;
using offnet::test::Inputs;
using offnet::test::run_gpu;
using offnet::test::Tolerance;
using GT = std::vector<gpu::GpuTensor>;

namespace {

// tokens [P, C] placed at channel `offset` of a [P, stride] map filled with `fill`.
Tensor embed(const Tensor& tokens, int stride, int offset, float fill) {
    const int64_t p = tokens.dim(0), c = tokens.dim(1);
    Tensor out({p, stride}, fill);
    for (int64_t i = 0; i < p; ++i)
        for (int64_t j = 0; j < c; ++j) out.data[i * stride + offset + j] = tokens.data[i * c + j];
    return out;
}

// Implicit GEMM vs the double-accumulated direct conv (the epilogue's adds and ReLU are exact up to
// one rounding each): the GEMM bar of core/tolerances.hpp.
const Tolerance& kConvTol = offnet::tolerances::kGemm;

}  // namespace

TEST(CnnOps, Conv2dIm2colMatchesDirectConv) {
    const Tolerance& tol = offnet::tolerances::kConvIm2col;
    struct Case {
        int cin, h, w, cout, k, stride, pad;
    };
    for (const Case& c : {Case{3, 17, 23, 8, 7, 2, 3}, Case{16, 9, 7, 12, 1, 2, 0}, Case{96, 6, 5, 20, 3, 1, 1},
                          Case{1, 1, 1, 3, 1, 1, 0}, Case{5, 4, 33, 7, 3, 2, 1}}) {
        const uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.k});
        const Tensor x = random_tensor({1, c.cin, c.h, c.w}, s), w = random_tensor({c.cout, c.cin, c.k, c.k}, s + 1);
        const Tensor b = random_tensor({c.cout}, s + 2);
        const ref::Conv2dOptions o{c.stride, c.stride, c.pad, c.pad, 1};
        EXPECT_CLOSE(ref::conv2d_im2col(x, w, &b, o), ref::conv2d(x, w, &b, o), tol);
    }
}

TEST(CnnOps, Conv2dGemmViewsAndEpilogue) {
    // Input read from a channel slice of a wider map, output written into a slice of another
    // (the other channels must stay untouched), with residual + ReLU + post-add.
    struct Case {
        int cin, h, w, cout, k, stride, pad, in_stride, in_offset, out_stride, out_offset;
    };
    for (const Case& c : {Case{8, 9, 7, 12, 3, 2, 1, 20, 8, 20, 4}, Case{64, 5, 11, 16, 1, 1, 0, 128, 64, 64, 48},
                          Case{4, 1, 1, 4, 3, 1, 1, 8, 0, 4, 0}, Case{16, 12, 10, 8, 1, 2, 0, 16, 0, 24, 16}}) {
        const uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.k, c.in_offset, c.out_offset});
        gpu::Conv2dShape shape{c.cin, c.h, c.w, c.cout, c.k, c.k, c.stride, c.stride, c.pad, c.pad, 1};
        shape.input_hwc = shape.output_hwc = true;
        const int64_t out_px = int64_t(shape.out_h()) * shape.out_w();
        Inputs in{random_tensor({1, c.cin, c.h, c.w}, s), random_tensor({c.cout, c.cin, c.k, c.k}, s + 1),
                  random_tensor({c.cout}, s + 2), random_tensor({out_px, c.cout}, s + 3),
                  random_tensor({out_px, c.cout}, s + 4)};
        constexpr float kUntouched = 7.5f;
        compare_op(
            name_of("conv2d_gemm_views", {c.cin, c.h, c.w, c.cout, c.k, c.in_offset, c.out_offset}), in,
            [&](const Inputs& x) {
                Tensor y = ref::chw_to_tokens(ref::conv2d(x[0], x[1], &x[2], {c.stride, c.stride, c.pad, c.pad, 1}));
                y = ref::add(ref::relu(ref::add(y, x[3])), x[4]);
                return embed(y, c.out_stride, c.out_offset, kUntouched);
            },
            [&](gpu::Gpu& g, const GT& x) {
                auto wide_in = gpu::upload(g, embed(ref::chw_to_tokens(in[0]), c.in_stride, c.in_offset, -3.0f), "in");
                auto y = gpu::upload(g, Tensor({out_px, c.out_stride}, kUntouched), "y");
                auto wg = gpu::upload(g, gpu::conv2d_gemm_weight_layout(in[1]), "w_gemm");
                return run_gpu(g, y, [&](vk::CommandSequence& q) {
                    gpu::conv2d_gemm(q, shape, wide_in, wg, x[2], y,
                                     {c.in_stride, c.in_offset, c.out_stride, c.out_offset}, {&x[3], true, &x[4]});
                });
            },
            kConvTol);
    }
}

TEST(CnnOps, Conv2dUpsample2MatchesUpsampleThenConv) {
    // Interpolation as the conv reads its input: the conv sees the x2 align_corners map (PyTorch's
    // float32 index arithmetic on both sides); each tap adds a 3-term lerp (~2 roundings) to the
    // conv's sums. In each form: the implicit GEMM (its 2e-4 bound) and the Winograd input
    // transform of F(2x2) and F(4x4) (their bars, kWinograd23 / kWinograd43), with one tile row a
    // chunk. Source sizes 1 (replicate), odd and even; a view.
    struct Case {
        int cin, h, w, cout, in_stride, in_offset, out_stride, out_offset;
    };
    for (const int m : {0, 2, 4}) {  // 0: implicit GEMM; else Winograd F(m x m, 3x3)
        SCOPED_TRACE(m ? "F(" + std::to_string(m) + "x" + std::to_string(m) + ", 3x3)" : "implicit GEMM");
        for (const Case& c :
             {Case{8, 3, 5, 12, 8, 0, 12, 0}, Case{16, 1, 1, 4, 32, 16, 8, 4}, Case{4, 6, 7, 8, 12, 4, 8, 0},
              Case{64, 4, 3, 20, 64, 0, 40, 20}, Case{12, 9, 5, 8, 12, 0, 8, 0}}) {
            const uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.in_offset});
            gpu::Conv2dShape shape{c.cin, c.h, c.w, c.cout, 3, 3, 1, 1, 1, 1, 1};
            shape.input_hwc = shape.output_hwc = true;
            gpu::Conv2dShape seen = shape;
            seen.in_h = 2 * c.h;
            seen.in_w = 2 * c.w;
            const int64_t out_px = int64_t(4) * c.h * c.w;
            Inputs in{random_tensor({1, c.cin, c.h, c.w}, s), random_tensor({c.cout, c.cin, 3, 3}, s + 1),
                      random_tensor({c.cout}, s + 2)};
            compare_op(
                name_of("conv2d_upsample2", {m, c.cin, c.h, c.w, c.cout, c.in_offset}), in,
                [&](const Inputs& x) {
                    const Tensor up = ref::resize_bilinear_align_corners(x[0], 2 * c.h, 2 * c.w);
                    return embed(ref::relu(ref::chw_to_tokens(ref::conv2d(up, x[1], &x[2], {1, 1, 1, 1, 1}))),
                                 c.out_stride, c.out_offset, 0.0f);
                },
                [&](gpu::Gpu& g, const GT& x) {
                    auto wide_in =
                        gpu::upload(g, embed(ref::chw_to_tokens(in[0]), c.in_stride, c.in_offset, 9.0f), "in");
                    auto y = gpu::upload(g, Tensor({out_px, c.out_stride}), "y");
                    const gpu::ConvViews views{c.in_stride, c.in_offset, c.out_stride, c.out_offset};
                    if (!m) {
                        auto wg = gpu::upload(g, gpu::conv2d_gemm_weight_layout(in[1]), "w_gemm");
                        return run_gpu(g, y, [&](vk::CommandSequence& q) {
                            gpu::conv2d_upsample2(q, shape, wide_in, wg, x[2], y, views, {nullptr, true});
                        });
                    }
                    const std::vector<gpu::GpuTensor> u = gpu::upload_winograd_weight(g, in[1], m, "u");
                    const int64_t floats = gpu::winograd_scratch_floats(seen, m, 0);  // one tile row
                    const gpu::WinogradScratch scratch{gpu::empty(g, {floats}, "v"), gpu::empty(g, {floats}, "m")};
                    return run_gpu(g, y, [&](vk::CommandSequence& q) {
                        gpu::conv2d_winograd_upsample2(q, shape, wide_in, u, x[2], y, scratch, views, {nullptr, true});
                        EXPECT_TRUE(q.dispatched_variant(m == 4 ? "winograd_input_up2_f43" : "winograd_input_up2"))
                            << q.dispatched_variants_str();
                    });
                },
                m == 0   ? kConvTol
                : m == 2 ? tolerances::kWinograd23
                         : tolerances::kWinograd43);
        }
    }
}

TEST(CnnOps, Conv2dOutputPastOneStorageBinding) {
    // 1024 x 640 pixels x 64 channels = 168 MB of output: more than lavapipe's 128 MiB
    // maxStorageBufferRange, so the dispatcher writes it in row chunks (bound at offsets). The
    // output is a slice (stride 68) so chunk offsets are not a multiple of the slice width.
    const int h = 1024, w = 640, cin = 8, cout = 64;
    if (double(h) * w * 68 * 4 <= double(test::test_gpu().ctx.properties().limits.maxStorageBufferRange))
        GTEST_SKIP() << "this device binds the whole output at once (chunking runs on lavapipe and at "
                        "OFFNET_DEVICE_LIMITS=minimum)";
    gpu::Conv2dShape shape{cin, h, w, cout, 1, 1, 1, 1, 0, 0, 1};
    shape.input_hwc = shape.output_hwc = true;
    Inputs in{random_tensor({1, cin, h, w}, 5), random_tensor({cout, cin, 1, 1}, 6), random_tensor({cout}, 7)};
    compare_op(
        "conv2d_gemm_chunked", in,
        [&](const Inputs& x) {
            return embed(ref::chw_to_tokens(ref::conv2d_im2col(x[0], x[1], &x[2], {})), 68, 4, 0.0f);
        },
        [&](gpu::Gpu& g, const GT& x) {
            auto tokens = gpu::upload(g, ref::chw_to_tokens(in[0]), "tokens");
            auto y = gpu::upload(g, Tensor({int64_t(h) * w, 68}), "y");
            auto wg = gpu::upload(g, gpu::conv2d_gemm_weight_layout(in[1]), "w_gemm");
            EXPECT_GT(y.bytes(), double(g.ctx.properties().limits.maxStorageBufferRange)) << "not past one binding";
            return run_gpu(g, y, [&](vk::CommandSequence& q) {
                gpu::conv2d_gemm(q, shape, tokens, wg, x[2], y, {0, 0, 68, 4});
            });
        },
        kConvTol);
}

// Winograd F(2x2, 3x3) and F(4x4, 3x3) against the double-accumulated direct conv: odd and even
// sizes and sizes that are not multiples of the tile, 1-pixel maps, channel slices in and out,
// every epilogue, and scratch that holds one tile row, two, three or the whole map (chunks of
// tile rows). The bars are tolerances::kWinograd23 and kWinograd43.
struct WinogradCase {
    int cin, h, w, cout, in_stride, in_offset, out_stride, out_offset;
    int chunk_tile_rows;  // 0: the whole map in one chunk
    bool residual, post_mean;
};

Tensor run_winograd(gpu::Gpu& g, int m, const WinogradCase& c, const Inputs& in, const GT& x) {
    gpu::Conv2dShape shape{c.cin, c.h, c.w, c.cout, 3, 3, 1, 1, 1, 1, 1};
    shape.input_hwc = shape.output_hwc = true;
    const int64_t px = int64_t(c.h) * c.w;
    auto wide_in = gpu::upload(g, embed(ref::chw_to_tokens(in[0]), c.in_stride, c.in_offset, -3.0f), "in");
    auto y = gpu::upload(g, Tensor({px, c.out_stride}, 7.5f), "y");
    const std::vector<gpu::GpuTensor> u = gpu::upload_winograd_weight(g, in[1], m, "u");
    // A budget of 0 bytes: one tile row.
    const int64_t floats = c.chunk_tile_rows ? c.chunk_tile_rows * gpu::winograd_scratch_floats(shape, m, 0)
                                             : gpu::winograd_scratch_floats(shape, m, int64_t(1) << 30);
    const gpu::WinogradScratch scratch{gpu::empty(g, {floats}, "v"), gpu::empty(g, {floats}, "m")};
    const gpu::ConvEpilogue e{c.residual ? &x[3] : nullptr, true, c.post_mean ? &x[4] : nullptr, c.post_mean};
    return run_gpu(g, y, [&](vk::CommandSequence& q) {
        gpu::conv2d_winograd(q, shape, wide_in, u, x[2], y, scratch,
                             {c.in_stride, c.in_offset, c.out_stride, c.out_offset}, e);
        const std::string suffix = m == 4 ? "_f43" : "";
        EXPECT_TRUE(q.dispatched_variant("winograd_input" + suffix) && q.dispatched_variant("winograd_output" + suffix))
            << q.dispatched_variants_str();
    });
}

TEST(CnnOps, Conv2dWinogradMatchesDirectConv) {
    for (const int m : {2, 4}) {
        SCOPED_TRACE("F(" + std::to_string(m) + "x" + std::to_string(m) + ", 3x3)");
        for (const WinogradCase& c : {WinogradCase{4, 1, 1, 4, 4, 0, 4, 0, 0, false, false},
                                      WinogradCase{8, 5, 7, 12, 20, 8, 20, 4, 1, true, false},
                                      WinogradCase{12, 6, 9, 20, 12, 0, 20, 0, 2, false, true},
                                      WinogradCase{64, 13, 11, 64, 128, 64, 64, 0, 0, true, true},
                                      WinogradCase{20, 2, 3, 8, 20, 0, 16, 8, 1, false, false},
                                      WinogradCase{128, 7, 4, 36, 128, 0, 36, 0, 3, true, false},
                                      WinogradCase{512, 9, 10, 16, 512, 0, 16, 0, 0, false, false}}) {
            const uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.in_offset, c.chunk_tile_rows});
            const int64_t px = int64_t(c.h) * c.w;
            Inputs in{random_tensor({1, c.cin, c.h, c.w}, s), random_tensor({c.cout, c.cin, 3, 3}, s + 1),
                      random_tensor({c.cout}, s + 2), random_tensor({px, c.cout}, s + 3),
                      random_tensor({px, c.cout}, s + 4)};
            compare_op(
                name_of("conv2d_winograd", {m, c.cin, c.h, c.w, c.cout, c.in_offset, c.out_offset, c.chunk_tile_rows}),
                in,
                [&](const Inputs& x) {
                    Tensor y = ref::chw_to_tokens(ref::conv2d(x[0], x[1], &x[2], {1, 1, 1, 1, 1}));
                    if (c.residual) y = ref::add(y, x[3]);
                    y = ref::relu(y);
                    if (c.post_mean) {
                        y = ref::add(y, x[4]);
                        for (float& v : y.data) v *= 0.5f;
                    }
                    return embed(y, c.out_stride, c.out_offset, 7.5f);
                },
                [&](gpu::Gpu& g, const GT& x) { return run_winograd(g, m, c, in, x); },
                m == 2 ? tolerances::kWinograd23 : tolerances::kWinograd43);
        }
    }
}

TEST(CnnOps, Conv2dWinogradOutputPastOneStorageBinding) {
    // 512 x 520 pixels x 132 channels (a slice) of output: past lavapipe's 128 MiB
    // maxStorageBufferRange, so the output transform binds each chunk's rows at an offset (F(4x4):
    // chunks of 3 tile rows are 12 output rows).
    // Every binding but the first starts at the last aligned texel before its first output.
    const WinogradCase c{8, 512, 520, 64, 8, 0, 132, 4, 3, false, false};
    if (double(c.h) * c.w * c.out_stride * 4 <= double(test::test_gpu().ctx.properties().limits.maxStorageBufferRange))
        GTEST_SKIP() << "this device binds the whole output at once (chunked bindings run on lavapipe and at "
                        "OFFNET_DEVICE_LIMITS=minimum)";
    const int64_t px = int64_t(c.h) * c.w;
    Inputs in{random_tensor({1, c.cin, c.h, c.w}, 15), random_tensor({c.cout, c.cin, 3, 3}, 16),
              random_tensor({c.cout}, 17), Tensor({px, c.cout}), Tensor({px, c.cout})};
    compare_op(
        "conv2d_winograd_chunked", in,
        [&](const Inputs& x) {
            return embed(ref::relu(ref::chw_to_tokens(ref::conv2d_im2col(x[0], x[1], &x[2], {1, 1, 1, 1, 1}))), 132, 4,
                         7.5f);
        },
        [&](gpu::Gpu& g, const GT& x) { return run_winograd(g, 4, c, in, x); }, tolerances::kWinograd43);
}

// What bench reports as executed work: F(m x m, 3x3) multiplies (m + 2)^2 per m x m outputs and
// channel pair where the direct conv multiplies 9 m^2, so a map that the tiles cover exactly takes
// 16/36 (F(2x2)) or 36/144 (F(4x4)) of the direct FLOPs; partial tiles cost whole ones.
TEST(CnnOps, WinogradExecutedFlopsAreItsGemmsMultiplies) {
    blocks::DeviceConv c;
    c.cin = 64;
    c.cout = 32;
    c.kernel = 3;
    const double direct = 2.0 * 8 * 8 * 64 * 32 * 9;
    EXPECT_DOUBLE_EQ(blocks::executed_conv_flops(c, 8, 8), direct);
    c.form = blocks::ConvForm::Winograd23;
    EXPECT_DOUBLE_EQ(blocks::executed_conv_flops(c, 8, 8), direct * 16 / 36);
    c.form = blocks::ConvForm::Winograd43;
    EXPECT_DOUBLE_EQ(blocks::executed_conv_flops(c, 8, 8), direct * 36 / 144);
    EXPECT_DOUBLE_EQ(blocks::executed_conv_flops(c, 7, 5), 2.0 * (2 * 2) * 36 * 64 * 32);  // 2 x 2 tiles
}

TEST(CnnOps, Conv2dWinogradRefusesWhatItCannotRun) {
    gpu::Gpu& g = test::test_gpu();
    gpu::Conv2dShape shape{8, 6, 6, 8, 3, 3, 1, 1, 1, 1, 1};
    shape.input_hwc = shape.output_hwc = true;
    EXPECT_TRUE(gpu::conv2d_winograd_supported(shape));
    for (auto change : {+[](gpu::Conv2dShape& s) { s.stride_y = s.stride_x = 2; },
                        +[](gpu::Conv2dShape& s) { s.kernel_h = s.kernel_w = 1, s.pad_y = s.pad_x = 0; },
                        +[](gpu::Conv2dShape& s) { s.cin = 6; }, +[](gpu::Conv2dShape& s) { s.pad_y = s.pad_x = 0; }}) {
        gpu::Conv2dShape other = shape;
        change(other);
        EXPECT_FALSE(gpu::conv2d_winograd_supported(other));
    }
    auto x = gpu::empty(g, {36, 8}, "x"), y = gpu::empty(g, {36, 8}, "y"), b = gpu::empty(g, {8}, "b");
    std::vector<gpu::GpuTensor> u(16, gpu::empty(g, {8, 8}, "u"));
    const int64_t row = 3 * 16 * 8;
    const gpu::WinogradScratch small{gpu::empty(g, {row - 4}, "v"), gpu::empty(g, {row - 4}, "m")};
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    EXPECT_THAT(error_of([&] { gpu::conv2d_winograd(seq, shape, x, u, b, y, small); }),
                testing::HasSubstr("less than one tile row"));
    std::vector<gpu::GpuTensor> fifteen(15, u[0]);
    const gpu::WinogradScratch enough{gpu::empty(g, {row}, "v"), gpu::empty(g, {row}, "m")};
    EXPECT_THAT(error_of([&] { gpu::conv2d_winograd(seq, shape, x, fifteen, b, y, enough); }),
                testing::HasSubstr("36 (F(4x4, 3x3)) matrices"));
    seq.end();
}

TEST(CnnOps, MaxPool2d) {
    const Tolerance& exact = offnet::tolerances::kExact;  // max of the same floats
    struct Case {
        int c, h, w, k, stride, pad, in_stride, in_offset;
    };
    for (const Case& c :
         {Case{4, 1, 1, 3, 2, 1, 4, 0}, Case{8, 7, 9, 3, 2, 1, 16, 8}, Case{64, 16, 10, 3, 2, 1, 320, 0},
          Case{12, 5, 6, 2, 2, 0, 12, 0}, Case{4, 6, 6, 3, 1, 1, 8, 4}}) {
        const uint32_t s = seed_of({c.c, c.h, c.w, c.k, c.in_offset});
        Inputs in{random_tensor({1, c.c, c.h, c.w}, s)};
        const gpu::MaxPoolShape shape{c.c, c.h, c.w, c.k, c.stride, c.pad, c.in_stride, c.in_offset};
        compare_op(
            name_of("maxpool2d", {c.c, c.h, c.w, c.k, c.in_offset}), in,
            [&](const Inputs& x) { return ref::chw_to_tokens(ref::maxpool2d(x[0], c.k, c.stride, c.pad)); },
            [&](gpu::Gpu& g, const GT&) {
                auto wide = gpu::upload(g, embed(ref::chw_to_tokens(in[0]), c.in_stride, c.in_offset, 99.0f), "in");
                auto y = gpu::empty(g, {int64_t(shape.out_h()) * shape.out_w(), c.c}, "y");
                return run_gpu(g, y, [&](vk::CommandSequence& q) { gpu::maxpool2d(q, shape, wide, y); });
            },
            exact);
    }
}

TEST(CnnOps, ViewsThatOverrunAreErrors) {
    gpu::Gpu& g = test::test_gpu();
    gpu::Conv2dShape shape{8, 4, 4, 8, 1, 1, 1, 1, 0, 0, 1};
    shape.input_hwc = shape.output_hwc = true;
    auto x = gpu::empty(g, {16, 8}, "x"), w = gpu::empty(g, {8, 8}, "w"), b = gpu::empty(g, {8}, "b");
    auto y = gpu::empty(g, {16, 8}, "y");
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    EXPECT_THROW(gpu::conv2d_gemm(seq, shape, x, w, b, y, {8, 4, 0, 0}), Error);   // channels 4..12 of 8
    EXPECT_THROW(gpu::conv2d_gemm(seq, shape, x, w, b, y, {0, 0, 8, 2}), Error);   // offset not a texel
    EXPECT_THROW(gpu::conv2d_gemm(seq, shape, x, w, b, y, {0, 0, 16, 0}), Error);  // y too small for stride 16
    EXPECT_THROW(gpu::maxpool2d(seq, {8, 4, 4, 3, 2, 1, 8, 4}, x, gpu::empty(g, {4, 8}, "p")), Error);
    seq.end();
}

TEST(CnnOps, SpaceToDepthMatchesReference) {
    // A pure gather (values copied, zeros outside): exact. Odd sizes, maps larger and smaller
    // than the image's blocks, one and three channels, OFF-Net's block 4 / pad 3 among them.
    const Tolerance& exact = offnet::tolerances::kExact;
    struct Case {
        int c, h, w, block, pad, blocks_h, blocks_w;
    };
    for (const Case& c : {Case{3, 17, 23, 4, 3, 6, 7}, Case{1, 5, 4, 2, 1, 4, 3}, Case{3, 64, 96, 4, 3, 17, 25},
                          Case{2, 3, 3, 4, 0, 2, 2}}) {
        Inputs in{random_tensor({1, c.c, c.h, c.w}, seed_of({c.c, c.h, c.w, c.block, c.pad}))};
        const gpu::SpaceToDepthShape sd{c.block, c.pad, c.blocks_h, c.blocks_w, 0};
        const int width = gpu::space_to_depth_token_width(c.c, c.block);
        compare_op(
            name_of("space_to_depth", {c.c, c.h, c.w, c.block, c.pad}), in,
            [&](const Inputs& x) { return ref::space_to_depth(x[0], c.block, c.pad, c.blocks_h, c.blocks_w); },
            [&](gpu::Gpu& g, const GT& x) {
                auto y = gpu::upload(g, Tensor({int64_t(c.blocks_h) * c.blocks_w, width}, 5.0f), "y");
                return run_gpu(g, y,
                               [&](vk::CommandSequence& q) { gpu::space_to_depth(q, x[0], c.c, c.h, c.w, sd, y); });
            },
            exact);
    }
}

TEST(CnnOps, SpaceToDepthConvEqualsStridedConv) {
    // OFF-Net's stage-1 patch embedding (7x7, stride 4, pad 3 on a 3-channel image) as a 2x2
    // stride-1 conv over 4x4 space-to-depth tokens, on the GPU, against the direct strided conv
    // of the CPU reference: the same sums over a different order (and zero terms), the GEMM bar.
    struct Case {
        int cin, h, w, cout, k, stride, pad;
    };
    for (const Case& c : {Case{3, 32, 64, 64, 7, 4, 3}, Case{3, 19, 13, 8, 7, 4, 3}, Case{1, 9, 10, 4, 3, 2, 1}}) {
        const uint32_t s = seed_of({c.cin, c.h, c.w, c.cout, c.k});
        Inputs in{random_tensor({1, c.cin, c.h, c.w}, s), random_tensor({c.cout, c.cin, c.k, c.k}, s + 1),
                  random_tensor({c.cout}, s + 2)};
        const gpu::SpaceToDepthShape sd = gpu::space_to_depth_for_conv(c.h, c.w, c.k, c.stride, c.pad);
        const int width = gpu::space_to_depth_token_width(c.cin, sd.block);
        gpu::Conv2dShape shape{width, sd.blocks_h, sd.blocks_w, c.cout, sd.taps, sd.taps, 1, 1, 0, 0, 1};
        shape.input_hwc = shape.output_hwc = true;
        compare_op(
            name_of("space_to_depth_conv", {c.cin, c.h, c.w, c.cout, c.k}), in,
            [&](const Inputs& x) {
                return ref::chw_to_tokens(ref::conv2d(x[0], x[1], &x[2], {c.stride, c.stride, c.pad, c.pad, 1}));
            },
            [&](gpu::Gpu& g, const GT& x) {
                auto tokens = gpu::empty(g, {int64_t(sd.blocks_h) * sd.blocks_w, width}, "s2d");
                auto wg =
                    gpu::upload(g, gpu::conv2d_gemm_weight_layout(gpu::space_to_depth_conv_weight(in[1], sd.block)),
                                "w_s2d");
                auto y = gpu::empty(g, {int64_t(shape.out_h()) * shape.out_w(), c.cout}, "y");
                return run_gpu(g, y, [&](vk::CommandSequence& q) {
                    gpu::space_to_depth(q, x[0], c.cin, c.h, c.w, sd, tokens);
                    gpu::conv2d_gemm(q, shape, tokens, wg, x[2], y);
                });
            },
            kConvTol);
    }
}
