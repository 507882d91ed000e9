// SNE-RoadSeg (and RoadSeg with depth): architecture read off the checkpoint, entries against
// the spec's list, and parity of the CPU reference and the Vulkan forward pass with PyTorch 1.13
// on seeded random checkpoints written by scripts/golden/make_sne_roadseg_golden.py (our own PyTorch
// definition with the published entry names; BatchNorm statistics calibrated, not identity).
//
// Bar (the issue's): logits max abs <= 1e-3, and the class agrees on >= 99.99% of the pixels
// whose reference margin exceeds 2e-3 (the output passes BN + ReLU, so 0/0 ties are common and
// undecidable). The fp32 error is reordered sums through ~160 layers, with the calibrated
// BatchNorms rescaling it at each: measured at 96x64 (CPU and device alike) logits max abs
// 1.5e-4, NMSE 7.7e-10; the deepest maps (x4_1, x5_0) max abs 3.3e-4, NMSE 1.1e-9. NMSE bar 1e-8
// (~10x). Intermediate maps (O(1)) get the same 1e-3 abs-or-rel.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <fstream>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/model.hpp"
#include "support/conv_forms.hpp"
#include "support/golden.hpp"
#include "support/model_parity.hpp"
#include "support/spec_entries.hpp"

using namespace offnet;

namespace {

const test::ModelParityBar kRoadSegBar{{1e-3, 0.0, 1e-8}, {1e-3, 1e-3, 1e-8}, 2e-3, 0.9999};
// fp16 storage: every stored weight and activation rounded to binary16 (2^-11 relative). This
// network amplifies any rounding the same way at every depth: fp32 and fp16 NMSE differ by the
// same ~1e6 factor at x1_0 (1.8e-13 vs 1.7e-7) and at x5_0 (7.4e-10 vs 8.7e-4). Measured on the
// 96x64 golden: logits max abs 0.12 (values O(0.5)), NMSE 7.6e-4, the class agrees on 99.49%
// of the pixels whose margin exceeds 2e-2; the deepest maps NMSE <= 1.1e-3. Bar: NMSE 3e-3
// (25 dB), abs-or-rel 0.3 (logits) / 0.6 (maps), class agreement >= 99% where the margin
// exceeds 2e-2. fp16 storage is a lossy option for this 160-layer network; fp32 is the default.
const test::ModelParityBar kRoadSegFp16Bar{{0.3, 0.3, 3e-3}, {0.6, 0.6, 3e-3}, 2e-2, 0.99};

std::string golden(const std::string& variant) { return test::roadseg_golden(variant, 0, "96x64,64x96"); }

}  // namespace

TEST(SneRoadSegModel, EntriesMatchTheSpecList) {
    // tests/fixtures/spec/state_dict_sne_roadseg.txt: the published model's state_dict, read off
    // torch 1.13 + torchvision 0.14 (the spec's).
    const auto spec = test::read_spec_entries("state_dict_sne_roadseg.txt");
    ASSERT_FALSE(spec.empty()) << "spec list missing";
    const StateDict st = random_model_state("sne-roadseg", 1);
    ASSERT_EQ(spec.size(), 2077u);
    ASSERT_EQ(st.size(), spec.size());
    for (const auto& [name, shape] : spec) {
        ASSERT_TRUE(st.contains(name)) << name;
        if (st.tensors.count(name)) {
            EXPECT_EQ(test::spec_shape(st.tensors.at(name).shape), shape) << name;
        }
    }
    const ModelInfo info = identify_model(st);
    EXPECT_EQ(info.kind, ModelKind::SneRoadSeg);
    EXPECT_EQ(info.parameters, 201324806);  // the spec's count; the paper's 201.3M
    EXPECT_EQ(info.output_divisor, 1);
    EXPECT_EQ(info.second_input, SecondInput::Normals);
    ASSERT_TRUE(info.paper_row.has_value());
    EXPECT_DOUBLE_EQ(info.paper_row->iou, 81.2);
}

TEST(SneRoadSegModel, DepthVariantIsRecognised) {
    const StateDict st = random_model_state("roadseg-depth", 2);
    const ModelInfo info = identify_model(st);
    EXPECT_EQ(info.kind, ModelKind::RoadSegDepth);
    EXPECT_EQ(info.second_channels, 1);
    EXPECT_EQ(info.second_input_flag(), "--depth");
    EXPECT_EQ(info.parameters, 201318534);
    EXPECT_FALSE(info.paper_row.has_value());
}

TEST(SneRoadSegModel, DamagedCheckpointsNameTheEntry) {
    StateDict st = random_model_state("sne-roadseg", 3);
    st.tensors.erase("conv2_2.conv1.weight");
    st.tensors["up3_1.conv1.bias"] = Tensor({255});
    try {
        identify_model(st);
        FAIL() << "accepted a damaged checkpoint";
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("SNE-RoadSeg"), std::string::npos) << m;
        EXPECT_NE(m.find("missing entry 'conv2_2.conv1.weight'"), std::string::npos) << m;
        EXPECT_NE(m.find("'up3_1.conv1.bias' has shape 255, expected 256"), std::string::npos) << m;
    }
}

TEST(SneRoadSegModel, UnknownCheckpointNamesTheKnownArchitectures) {
    StateDict st;
    st.tensors["backbone.stem.weight"] = Tensor({8, 3, 3, 3});
    try {
        identify_model(st);
        FAIL();
    } catch (const Error& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("backbone.stem.weight"), std::string::npos) << m;
        EXPECT_NE(m.find("OFF-Net"), std::string::npos) << m;
        EXPECT_NE(m.find("SNE-RoadSeg"), std::string::npos) << m;
    }
}

TEST(SneRoadSegModel, InputsOfTheWrongKindOrSizeAreErrors) {
    const ModelInfo info = identify_model(random_model_state("sne-roadseg", 4));
    EXPECT_THROW(info.check_inputs(Tensor({1, 3, 64, 96}), Tensor({1, 1, 64, 96})), Error);  // depth to a normals model
    EXPECT_THROW(info.check_inputs(Tensor({1, 3, 48, 64}), Tensor({1, 3, 48, 64})), Error);  // 48 % 32
    EXPECT_THROW(info.check_inputs(Tensor({1, 3, 64, 96}), Tensor({1, 3, 64, 64})), Error);
    EXPECT_NO_THROW(info.check_inputs(Tensor({1, 3, 64, 96}), Tensor({1, 3, 64, 96})));
    try {
        info.check_size(1280, 720);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("multiple of 32"), std::string::npos) << e.what();
    }
}

// Each 3x3 conv's form is chosen at load (blocks::choose_conv_form) and recorded per layer
// (profile on). The upsample layers read the x2 upsampled map in either form: F(4x4)
// (winograd_input_up2_f43) for up2_* (256 -> 64), F(2x2) for up3_* to up5_0 (512 -> 256 to 2048
// -> 1024), the implicit GEMM (conv2d_vec4_up2) for final (64 -> 2: too few outputs). The
// encoders' 3x3 convs take Winograd in stages 1-2 only (roadseg::encoder_winograd_allowed), the
// widest stored-input decoder convs none. Forcing every conv to the implicit GEMM changes the
// logits by rounding only: the two runs agree within NMSE 1e-9 (each conv's error is within
// tolerances::kWinograd23 / kWinograd43; the network's fp32 NMSE against float64 PyTorch is
// 7.7e-10, above).
TEST(SneRoadSegModel, EachConvTakesItsRecordedFormAndTheFormsAgree) {
    const StateDict state = random_model_state("sne-roadseg", 5);
    const int w = 64, h = 64;
    const Tensor rgb = random_tensor({1, 3, h, w}, 1, 0.0f, 1.0f), normals = random_tensor({1, 3, h, w}, 2);
    using test::dispatched;
    const auto of = test::variants_of;
    const test::ConvFormRun chosen = test::run_with_conv_form(state, w, h, rgb, normals, ""),
                            direct = test::run_with_conv_form(state, w, h, rgb, normals, "direct");
    for (const char* conv : {"up2_0.conv1", "up2_3.conv1"})
        EXPECT_TRUE(dispatched(chosen, conv, "winograd_input_up2_f43")) << of(chosen, conv);
    for (const char* conv : {"up3_2.conv1", "up4_0.conv1", "up5_0.conv1"})
        EXPECT_TRUE(dispatched(chosen, conv, "winograd_input_up2")) << of(chosen, conv);
    EXPECT_TRUE(dispatched(chosen, "final.conv1", "conv2d_vec4_up2*")) << of(chosen, "final.conv1");
    EXPECT_TRUE(dispatched(chosen, "conv1_1.conv1", "winograd_input_f43")) << of(chosen, "conv1_1.conv1");
    EXPECT_TRUE(dispatched(chosen, "conv2_1.conv2", "winograd_input")) << of(chosen, "conv2_1.conv2");
    EXPECT_TRUE(dispatched(chosen, "encoder_rgb_layer2.1.conv2", "winograd_input_f43"))
        << of(chosen, "encoder_rgb_layer2.1.conv2");
    for (const char* conv :
         {"conv4_1.conv1", "final.conv1", "encoder_rgb_layer3.1.conv2", "encoder_another_layer4.2.conv2"})
        EXPECT_FALSE(dispatched(chosen, conv, "winograd*")) << of(chosen, conv);
    for (auto& [label, v] : direct.variants) EXPECT_EQ(v.find("winograd"), std::string::npos) << label << ": " << v;
    const check::Comparison c =
        check::compare(chosen.logits, direct.logits, {1e30, 1e30, 1e-9, "forms", "rounding only"});
    EXPECT_LE(c.nmse, 1e-9) << c.summary();
}

TEST(SneRoadSegParity, Sne96x64CpuAndDeviceZipCheckpoint) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden("sne");
    test::check_model_against_torch(dir + "/weights.pth", dir + "/96x64", true, true, kRoadSegBar);
}

TEST(SneRoadSegParity, Sne64x96CpuAndDeviceLegacyCheckpoint) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden("sne");
    test::check_model_against_torch(dir + "/weights_legacy.pth", dir + "/64x96", true, true, kRoadSegBar);
}

TEST(SneRoadSegParity, Depth96x64CpuAndDevice) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden("depth");
    test::check_model_against_torch(dir + "/weights.pth", dir + "/96x64", true, true, kRoadSegBar);
}

TEST(SneRoadSegParity, Sne96x64DeviceFp16Storage) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden("sne");
    GpuNetworkOptions fp16;
    fp16.fp16_storage = true;
    test::check_model_against_torch(dir + "/weights.pth", dir + "/96x64", false, true, kRoadSegFp16Bar, fp16);
}
