// FuseNet: architecture read off the checkpoint, entries against the spec's list, the pooling ops
// (tie rule, odd H/16), and parity of the CPU reference and the Vulkan forward pass with PyTorch
// 1.13 on seeded random checkpoints written by scripts/golden/make_fusenet_golden.py (our own PyTorch
// definition with the published entry names; BatchNorm statistics calibrated, not identity;
// sparse depth inputs, so all-zero pooling windows occur and the tie rule decides).
//
// Bar (the issue's): logits max abs <= 1e-3 and the class agrees on >= 99.99% of the pixels
// (those whose reference margin exceeds 2e-3: 99.9% of them in these goldens). fp32 sums reordered
// through 26 convs: measured below, NMSE bar 1e-8.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "host/ops/gpu_ops.hpp"
#include "offnet/error.hpp"
#include "offnet/model.hpp"
#include "reference/ops/ref_ops.hpp"
#include "support/compare_op.hpp"
#include "support/conv_forms.hpp"
#include "support/golden.hpp"
#include "support/model_parity.hpp"
#include "support/spec_entries.hpp"

using namespace offnet;

namespace {

const test::ModelParityBar kFuseNetBar{{1e-3, 0.0, 1e-8}, {1e-3, 1e-3, 1e-8}, 2e-3, 0.9999};

std::string golden() { return test::fusenet_golden(0, "96x64,176x112"); }

// Downloads a uint32 tensor (stored in a float32 GpuTensor) bit for bit.
std::vector<uint32_t> download_bits(const gpu::GpuTensor& t) {
    const Tensor f = gpu::download(t);
    std::vector<uint32_t> out(f.data.size());
    std::memcpy(out.data(), f.data.data(), out.size() * 4);
    return out;
}

}  // namespace

TEST(FuseNetModel, EntriesMatchTheSpecList) {
    const auto spec = test::read_spec_entries("state_dict_fusenet.txt");
    ASSERT_FALSE(spec.empty()) << "spec list missing";
    ASSERT_EQ(spec.size(), 268u);
    const StateDict st = random_model_state("fusenet", 1);
    ASSERT_EQ(st.size(), spec.size());
    for (const auto& [name, shape] : spec) {
        ASSERT_TRUE(st.contains(name)) << name;
        if (!st.tensors.count(name)) continue;
        EXPECT_EQ(test::spec_shape(st.tensors.at(name).shape), shape) << name;
    }
    const ModelInfo info = identify_model(st);
    EXPECT_EQ(info.kind, ModelKind::FuseNet);
    EXPECT_EQ(info.parameters, 44166146);  // the published code's (the paper says 50.0M)
    EXPECT_EQ(info.size_multiple, 16);
    EXPECT_EQ(info.second_input, SecondInput::Depth);
    ASSERT_TRUE(info.paper_row.has_value());
    EXPECT_DOUBLE_EQ(info.paper_row->iou, 66.0);
}

TEST(FuseNetModel, AnyLabelCountAndNamedErrors) {
    StateDict st = random_model_state("fusenet", 2);
    // 41 labels (the published NYU weights): only the classifier changes.
    st.tensors["CBR1_RGB_DEC.3.weight"] = Tensor({41, 64, 3, 3});
    st.tensors["CBR1_RGB_DEC.3.bias"] = Tensor({41});
    EXPECT_EQ(identify_model(st).num_classes, 41);
    EXPECT_FALSE(identify_model(st).paper_row.has_value());
    st.tensors.erase("CBR3_DEPTH_ENC.6.weight");
    try {
        identify_model(st);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("FuseNet"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("missing entry 'CBR3_DEPTH_ENC.6.weight'"), std::string::npos) << e.what();
    }
    const ModelInfo info = identify_model(random_model_state("fusenet", 3));
    EXPECT_THROW(info.check_size(96, 72), Error);                                            // 72 % 16
    EXPECT_NO_THROW(info.check_size(176, 112));                                              // H/16 = 7
    EXPECT_THROW(info.check_inputs(Tensor({1, 3, 64, 96}), Tensor({1, 3, 64, 96})), Error);  // normals, not depth
}

TEST(FuseNetOps, MaxPool2x2IndicesFirstMaximumWins) {
    // Ties on purpose: whole windows of zeros (post-ReLU), repeated maxima, and 1/8 of the values
    // quantised so that equal maxima are common. The values are exact (a max picks one input); the
    // offsets must equal the reference's first-maximum rule, element by element.
    for (auto [c, h, w] : std::vector<std::array<int, 3>>{{4, 2, 2}, {8, 6, 10}, {64, 14, 22}, {12, 7, 9}}) {
        SCOPED_TRACE(std::to_string(c) + "x" + std::to_string(h) + "x" + std::to_string(w));
        Tensor x = random_tensor({1, c, h, w}, uint32_t(c * 100 + h), -1.0f, 1.0f);
        for (int64_t i = 0; i < x.numel(); ++i) {
            if (i % 3 == 0) x.data[i] = 0.0f;                                 // post-ReLU zeros
            if (i % 8 == 1) x.data[i] = std::round(x.data[i] * 2.0f) / 2.0f;  // repeated values
            x.data[i] = std::max(x.data[i], 0.0f);
        }
        const auto [want_y, want_off] = ref::maxpool2x2_with_offsets(x);
        gpu::Gpu& g = test::test_gpu();
        auto gx = gpu::upload(g, ref::chw_to_tokens(x), "x");
        const int64_t out_px = int64_t(h / 2) * (w / 2);
        auto gy = gpu::empty(g, {out_px, c}, "y"), goff = gpu::empty(g, {out_px * c / 4}, "offsets");
        gpu::run_now(g, [&](vk::CommandSequence& s) { gpu::maxpool2x2_indices(s, gx, c, h, w, gy, goff); });
        EXPECT_CLOSE(ref::tokens_to_chw(gpu::download(gy), h / 2, w / 2), want_y, offnet::tolerances::kExact);
        const std::vector<uint32_t> bits = download_bits(goff);
        int64_t wrong = 0, ties = 0;
        for (int64_t p = 0; p < out_px; ++p)
            for (int ch = 0; ch < c; ++ch) {
                const uint32_t got = (bits[p * c / 4 + ch / 4] >> (2 * (ch % 4))) & 3u;
                wrong += got != uint32_t(want_off.data[int64_t(ch) * out_px + p]);
                ties += want_y.data[int64_t(ch) * out_px + p] == 0.0f;
            }
        EXPECT_EQ(wrong, 0);
        if (h > 2) {
            EXPECT_GT(ties, 0) << "no tie exercised";
        }
    }
}

TEST(FuseNetOps, Conv2dOfUnpooledInputIncludingOddSizes) {
    // conv of max_unpool2d(x, offsets) against the CPU's unpool then conv; unpooled sizes 2h and
    // 2h + 1 (unpool5's output_size at H/16 = 7). The unpooling itself is exact (a value or zero),
    // so each form keeps its plain conv's bar: 2e-4 for the implicit GEMM, kWinograd23 and
    // kWinograd43 for the Winograd input transform of F(2x2) and F(4x4) (one tile row a chunk).
    for (const int m : {0, 2, 4}) {  // 0: implicit GEMM; else Winograd F(m x m, 3x3)
        const test::Tolerance& tol = m == 0   ? offnet::tolerances::kGemm
                                     : m == 2 ? offnet::tolerances::kWinograd23
                                              : offnet::tolerances::kWinograd43;
        for (auto [cin, h, w, cout, oh, ow] : std::vector<std::array<int, 6>>{
                 {4, 2, 3, 8, 4, 6}, {8, 3, 5, 12, 7, 11}, {64, 5, 4, 16, 10, 9}, {128, 4, 6, 8, 9, 12}}) {
            SCOPED_TRACE("form " + std::to_string(m) + ", " + std::to_string(cin) + " " + std::to_string(oh) + "x" +
                         std::to_string(ow));
            const uint32_t s = uint32_t(cin * 7 + oh);
            const Tensor x = random_tensor({1, cin, h, w}, s), wt = random_tensor({cout, cin, 3, 3}, s + 1);
            const Tensor b = random_tensor({cout}, s + 2);
            Tensor off({1, cin, h, w});
            Tensor packed({int64_t(h) * w * cin / 4});
            for (int64_t i = 0; i < off.numel(); ++i) off.data[i] = float((i * 7 + s) % 4);
            for (int64_t p = 0; p < int64_t(h) * w; ++p)
                for (int c = 0; c < cin; ++c) {
                    uint32_t bits;
                    std::memcpy(&bits, &packed.data[p * cin / 4 + c / 4], 4);
                    bits |= uint32_t(off.data[int64_t(c) * h * w + p]) << (2 * (c % 4));
                    std::memcpy(&packed.data[p * cin / 4 + c / 4], &bits, 4);
                }
            const Tensor want =
                ref::chw_to_tokens(ref::conv2d(ref::maxunpool2x2(x, off, oh, ow), wt, &b, {1, 1, 1, 1, 1}));
            gpu::Gpu& g = test::test_gpu();
            auto gx = gpu::upload(g, ref::chw_to_tokens(x), "x"), goff = gpu::upload(g, packed, "offsets");
            auto gb = gpu::upload(g, b, "b");
            auto gy = gpu::empty(g, {int64_t(oh) * ow, cout}, "y");
            gpu::Conv2dShape shape{cin, oh, ow, cout, 3, 3, 1, 1, 1, 1, 1};
            shape.input_hwc = shape.output_hwc = true;
            if (m == 0) {
                auto gw = gpu::upload(g, gpu::conv2d_gemm_weight_layout(wt), "w");
                gpu::run_now(g, [&](vk::CommandSequence& q) {
                    gpu::conv2d_unpool2(q, shape, h, w, gx, goff, gw, gb, gy);
                });
            } else {
                const std::vector<gpu::GpuTensor> u = gpu::upload_winograd_weight(g, wt, m, "u");
                const int64_t floats = gpu::winograd_scratch_floats(shape, m, 0);
                const gpu::WinogradScratch scratch{gpu::empty(g, {floats}, "v"), gpu::empty(g, {floats}, "m")};
                gpu::run_now(g, [&](vk::CommandSequence& q) {
                    gpu::conv2d_winograd_unpool2(q, shape, h, w, gx, goff, u, gb, gy, scratch);
                    EXPECT_TRUE(q.dispatched_variant(m == 4 ? "winograd_input_unpool2_f43" : "winograd_input_unpool2"))
                        << q.dispatched_variants_str();
                });
            }
            EXPECT_CLOSE(gpu::download(gy), want, tol);
        }
    }
}

TEST(FuseNetOps, MeanFusionEpilogue) {
    // (relu(conv + bias) + other) / 2: two roundings past the conv's; the Conv2dGemm bound.
    const test::Tolerance& tol = offnet::tolerances::kGemm;
    const Tensor x = random_tensor({1, 8, 5, 7}, 11), wt = random_tensor({12, 8, 3, 3}, 12),
                 b = random_tensor({12}, 13);
    const Tensor other = random_tensor({35, 12}, 14);
    const Tensor conv = ref::chw_to_tokens(ref::conv2d(x, wt, &b, {1, 1, 1, 1, 1}));
    const Tensor want = ref::mul(ref::add(ref::relu(conv), other), Tensor(conv.shape, 0.5f));
    gpu::Gpu& g = test::test_gpu();
    auto gx = gpu::upload(g, ref::chw_to_tokens(x), "x"), go = gpu::upload(g, other, "other");
    auto gw = gpu::upload(g, gpu::conv2d_gemm_weight_layout(wt), "w"), gb = gpu::upload(g, b, "b");
    auto gy = gpu::empty(g, {35, 12}, "y");
    gpu::Conv2dShape shape{8, 5, 7, 12, 3, 3, 1, 1, 1, 1, 1};
    shape.input_hwc = shape.output_hwc = true;
    gpu::run_now(g, [&](vk::CommandSequence& q) {
        gpu::conv2d_gemm(q, shape, gx, gw, gb, gy, {}, {nullptr, true, &go, true});
    });
    EXPECT_CLOSE(gpu::download(gy), want, tol);
}

TEST(FuseNetParity, At96x64CpuAndDeviceZipCheckpoint) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden();
    test::check_model_against_torch(dir + "/weights.pth", dir + "/96x64", true, true, kFuseNetBar);
}

TEST(FuseNetParity, At176x112OddSixteenthCpuAndDeviceLegacyCheckpoint) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden();
    test::check_model_against_torch(dir + "/weights_legacy.pth", dir + "/176x112", true, true, kFuseNetBar);
}

TEST(FuseNetModel, Fp16StorageIsAClearError) {
    GpuNetworkOptions fp16;
    fp16.fp16_storage = true;
    try {
        load_device_model(test::test_engine(), random_model_state("fusenet", 4), 64, 32, fp16);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("FuseNet"), std::string::npos) << e.what();
    }
}

// The form of each 3x3 conv is chosen per layer at load (blocks::choose_conv_form) and recorded:
// with profile on, each conv's stage lists its variants. Forcing every conv to the implicit GEMM,
// to Winograd F(2x2, 3x3) or to F(4x4, 3x3) changes the logits only by rounding: the runs agree
// within NMSE 1e-9 (each conv's own error is within tolerances::kWinograd23 / kWinograd43).
TEST(FuseNetModel, EachConvTakesItsRecordedFormAndTheFormsAgree) {
    const StateDict state = random_model_state("fusenet", 4);
    const int w = 48, h = 32;
    const Tensor rgb = random_tensor({1, 3, h, w}, 1, 0.0f, 1.0f), depth = random_tensor({1, 1, h, w}, 2, 0.0f, 1.0f);
    using test::dispatched;
    const test::ConvFormRun chosen = test::run_with_conv_form(state, w, h, rgb, depth, ""),
                            direct = test::run_with_conv_form(state, w, h, rgb, depth, "direct"),
                            f23 = test::run_with_conv_form(state, w, h, rgb, depth, "winograd23"),
                            f43 = test::run_with_conv_form(state, w, h, rgb, depth, "winograd43");
    // FuseNet's encoder takes no F(4x4) unless forced (its pooling; fusenet::conv_use): F(2x2) from
    // 128 input channels, the implicit GEMM below. Its decoder, unpooling convs included, takes
    // F(4x4) up to 128 x 128 channels and F(2x2) above; its classifier (64 -> 2) the implicit GEMM.
    const auto of = test::variants_of;
    EXPECT_FALSE(dispatched(chosen, "CBR1_RGB_ENC.3", "winograd*")) << of(chosen, "CBR1_RGB_ENC.3");
    EXPECT_TRUE(dispatched(chosen, "CBR2_RGB_ENC.3", "winograd_input")) << of(chosen, "CBR2_RGB_ENC.3");
    EXPECT_TRUE(dispatched(chosen, "CBR5_DEPTH_ENC.6", "winograd_output")) << of(chosen, "CBR5_DEPTH_ENC.6");
    for (auto& [label, v] : chosen.variants) {
        const bool encoder = label.find("_ENC") != std::string::npos;
        EXPECT_TRUE(!encoder || v.find("_f43") == std::string::npos) << label << ": " << v;
    }
    EXPECT_TRUE(dispatched(chosen, "CBR4_RGB_DEC.0", "winograd_input_unpool2")) << of(chosen, "CBR4_RGB_DEC.0");
    EXPECT_TRUE(dispatched(chosen, "CBR1_RGB_DEC.0", "winograd_input_unpool2_f43")) << of(chosen, "CBR1_RGB_DEC.0");
    EXPECT_TRUE(dispatched(chosen, "CBR2_RGB_DEC.3", "winograd_input_f43")) << of(chosen, "CBR2_RGB_DEC.3");
    EXPECT_TRUE(dispatched(chosen, "CBR1_RGB_DEC.3", "conv2d_vec4*")) << of(chosen, "CBR1_RGB_DEC.3");
    EXPECT_FALSE(dispatched(chosen, "CBR1_RGB_DEC.3", "winograd*")) << of(chosen, "CBR1_RGB_DEC.3");
    EXPECT_TRUE(dispatched(f23, "CBR1_RGB_ENC.3", "winograd_input")) << of(f23, "CBR1_RGB_ENC.3");
    EXPECT_TRUE(dispatched(f43, "CBR5_RGB_ENC.3", "winograd_input_f43")) << of(f43, "CBR5_RGB_ENC.3");
    EXPECT_TRUE(dispatched(f43, "CBR1_RGB_DEC.0", "winograd_input_unpool2_f43")) << of(f43, "CBR1_RGB_DEC.0");
    for (auto& [label, v] : direct.variants) EXPECT_EQ(v.find("winograd"), std::string::npos) << label << ": " << v;
    for (const test::ConvFormRun* r : {&direct, &f23, &f43}) {
        const check::Comparison c =
            check::compare(chosen.logits, r->logits, {1e30, 1e30, 1e-9, "forms", "rounding only"});
        EXPECT_LE(c.nmse, 1e-9) << c.summary();
    }
}
