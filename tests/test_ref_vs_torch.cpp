// The CPU reference ops against PyTorch: fixtures from scripts/golden/make_op_golden.py (rerun it to
// regenerate). Tolerances: PyTorch computes in float32 with its own summation order; our
// reference accumulates some sums in double, so differences are float32 rounding of the torch
// side: 1e-5 abs-or-rel for O(1) values, NMSE 1e-11.
#include <gtest/gtest.h>

#include "reference/ops/ref_ops.hpp"
#include "support/compare.hpp"

using namespace offnet;
using offnet::test::Tolerance;

namespace {
Tensor fx(const std::string& name) {
    return load_npy(std::string(OFFNET_SOURCE_DIR) + "/tests/fixtures/ops/" + name + ".npy");
}
const Tolerance& kTorch = offnet::tolerances::kTorchRef;
}  // namespace

TEST(RefVsTorch, Linear) {
    Tensor b = fx("linear_b");
    EXPECT_CLOSE(ref::linear(fx("linear_x"), fx("linear_w"), &b), fx("linear_y"), kTorch);
}

TEST(RefVsTorch, LayerNorm) {
    EXPECT_CLOSE(ref::layernorm(fx("layernorm_x"), fx("layernorm_gamma"), fx("layernorm_beta"), 1e-6f),
                 fx("layernorm_y"), kTorch);
}

TEST(RefVsTorch, Elementwise) {
    Tensor a = fx("ew_a"), b = fx("ew_b");
    EXPECT_CLOSE(ref::add(a, b), fx("ew_add"), kTorch);
    EXPECT_CLOSE(ref::mul(a, b), fx("ew_mul"), kTorch);
    EXPECT_CLOSE(ref::sigmoid(a), fx("ew_sigmoid"), kTorch);
    EXPECT_CLOSE(ref::gelu(a), fx("ew_gelu"), kTorch);
    EXPECT_CLOSE(ref::relu(a), fx("ew_relu"), kTorch);
}

TEST(RefVsTorch, Softmax) { EXPECT_CLOSE(ref::softmax(fx("softmax_x")), fx("softmax_y"), kTorch); }

TEST(RefVsTorch, Conv2d) {
    struct Case {
        const char* name;
        ref::Conv2dOptions opt;
    };
    for (const Case& c :
         {Case{"conv_patch", {4, 4, 3, 3, 1}}, Case{"conv_s2", {2, 2, 1, 1, 1}}, Case{"conv_dw", {1, 1, 1, 1, 12}},
          Case{"conv_sr", {8, 8, 0, 0, 1}}, Case{"conv_grp", {1, 1, 1, 1, 3}}}) {
        SCOPED_TRACE(c.name);
        std::string n = c.name;
        Tensor b = fx(n + "_b");
        Tensor y = ref::conv2d(fx(n + "_x"), fx(n + "_w"), &b, c.opt);
        EXPECT_EQ(y.shape, fx(n + "_y").shape);
        EXPECT_CLOSE(y, fx(n + "_y"), kTorch);
    }
}

TEST(RefVsTorch, ResizeBilinear) {
    Tensor x = fx("resize_x");
    for (auto [h, w] : std::vector<std::pair<int, int>>{{10, 14}, {20, 28}, {40, 56}, {13, 17}, {3, 4}}) {
        SCOPED_TRACE(std::to_string(h) + "x" + std::to_string(w));
        EXPECT_CLOSE(ref::resize_bilinear(x, h, w), fx("resize_y_" + std::to_string(h) + "x" + std::to_string(w)),
                     kTorch);
    }
}

TEST(RefVsTorch, Attention) {
    EXPECT_CLOSE(ref::attention(fx("attn_q"), fx("attn_k"), fx("attn_v"), 2), fx("attn_o"), kTorch);
}

TEST(RefVsTorch, BatchNormEval) {
    EXPECT_CLOSE(ref::batchnorm(fx("bn_x"), fx("bn_gamma"), fx("bn_beta"), fx("bn_mean"), fx("bn_var"), 1e-5f),
                 fx("bn_y"), kTorch);
}

TEST(RefVsTorch, MaxPool2d) {
    // A max of the same floats: exact.
    const Tolerance& exact = offnet::tolerances::kExact;
    EXPECT_CLOSE(ref::maxpool2d(fx("maxpool_x"), 3, 2, 1), fx("maxpool_y_3_2_1"), exact);
    EXPECT_CLOSE(ref::maxpool2d(fx("maxpool_x"), 2, 2, 0), fx("maxpool_y_2_2_0"), exact);
}

TEST(RefVsTorch, UpsampleAlignCorners) {
    // Same float32 index arithmetic as PyTorch: the weights are bit-identical; only the order of
    // the blend's multiply-adds may differ (a few ulp).
    for (const char* s : {"1x1", "3x5", "4x6", "11x20"}) {
        SCOPED_TRACE(s);
        const Tensor x = fx(std::string("upac_x_") + s);
        EXPECT_CLOSE(ref::resize_bilinear_align_corners(x, int(x.dim(2)) * 2, int(x.dim(3)) * 2),
                     fx(std::string("upac_y_") + s), kTorch);
    }
}

TEST(RefVsTorch, Conv2dIm2col) {
    // float32 GEMM of up to 864 O(1) terms (Eigen vs PyTorch, both float32, other orders):
    // 2e-5 abs-or-rel.
    const Tolerance tol{2e-5, 2e-5, 1e-11};
    struct Case {
        const char* name;
        ref::Conv2dOptions opt;
    };
    for (const Case& c : {Case{"im2col_stem", {2, 2, 3, 3, 1}}, Case{"im2col_ds", {2, 2, 0, 0, 1}},
                          Case{"im2col_wide", {1, 1, 1, 1, 1}}}) {
        SCOPED_TRACE(c.name);
        const std::string n = c.name;
        const Tensor b = fx(n + "_b");
        const Tensor y = ref::conv2d_im2col(fx(n + "_x"), fx(n + "_w"), &b, c.opt);
        EXPECT_EQ(y.shape, fx(n + "_y").shape);
        EXPECT_CLOSE(y, fx(n + "_y"), tol);
    }
}
