// The ORFD paper's ablation variants of OFF-Net (spec section 7; NetConfig::stages,
// cross_attention and depth_stream): parity of the CPU reference and the Vulkan pass against PyTorch
// (scripts/torch_models/torch_offnet.py, the published model changed as little as each variant needs) at two
// sizes, and each variant's paper row against the spec's tables. Same bars as b2's parity
// (tests/test_network.cpp): the variants run b2's kernels on fewer or other inputs.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <fstream>
#include <map>
#include <optional>
#include <regex>
#include <sstream>

#include "offnet/model.hpp"
#include "offnet/net_config.hpp"
#include "offnet/network.hpp"
#include "support/golden.hpp"
#include "support/network_parity.hpp"

using namespace offnet;

namespace {

void check_variant(const std::string& variant) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const test::Tolerance& tol = offnet::tolerances::kLogits;
    test::check_network_against_torch(test::net_golden(variant, 64, 64, 3), true, true, tol, 0.9999);
    test::check_network_against_torch(test::net_golden(variant, 96, 32, 4), true, true, tol, 0.9999);
}

// "| 2 | yes | 92.8 | ..." rows of the stage / cross-attention table, keyed "b2-s2" or "b2-sum".
std::map<std::string, PaperRow> spec_rows() {
    std::ifstream in(std::string(OFFNET_SOURCE_DIR) + "/tests/fixtures/spec/offnet_ablation_tables.md");
    std::stringstream text;
    text << in.rdbuf();
    const std::string s = text.str();
    const std::regex row(
        R"(\| ([1-4]) \| (yes|no) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \|)");
    std::map<std::string, PaperRow> out;
    for (auto it = std::sregex_iterator(s.begin(), s.end(), row); it != std::sregex_iterator(); ++it) {
        const std::smatch& m = *it;
        const std::string stages = m[1], ca = m[2];
        const std::string key = "b2" + std::string(stages == "4" ? "" : "-s" + stages) + (ca == "no" ? "-sum" : "");
        out[key] = {std::stod(m[3]), std::stod(m[4]), std::stod(m[5]), std::stod(m[6]), std::stod(m[7])};
    }
    return out;
}

}  // namespace

TEST(AblationParity, OneEncoderStage) { check_variant("b2-s1"); }
TEST(AblationParity, TwoEncoderStages) { check_variant("b2-s2"); }
TEST(AblationParity, ThreeEncoderStages) { check_variant("b2-s3"); }
TEST(AblationParity, FourStagesWithoutCrossAttention) { check_variant("b2-sum"); }
// RGB + depth: a 1-channel second stream through its own patch embedding (patch_embed1_depth).
TEST(AblationParity, RgbAndDepth) { check_variant("b2-depth"); }

// Each variant's registry row names its architecture and carries the paper's figures, as the
// spec's table gives them (eval prints them beside the measured ones).
TEST(AblationVariants, EachCarriesItsPaperRow) {
    const std::map<std::string, PaperRow> rows = spec_rows();
    ASSERT_EQ(rows.size(), 5u) << "the spec's stage / cross-attention table has 5 rows";
    for (const auto& [variant, want] : rows) {
        SCOPED_TRACE(variant);
        const ModelInfo info = architecture_info("offnet-" + variant);
        EXPECT_EQ(info.short_name, variant);
        ASSERT_TRUE(info.paper_row.has_value());
        EXPECT_DOUBLE_EQ(info.paper_row->accuracy, want.accuracy);
        EXPECT_DOUBLE_EQ(info.paper_row->precision, want.precision);
        EXPECT_DOUBLE_EQ(info.paper_row->recall, want.recall);
        EXPECT_DOUBLE_EQ(info.paper_row->f_score, want.f_score);
        EXPECT_DOUBLE_EQ(info.paper_row->iou, want.iou);
    }
    // The input table's RGB + depth rows: b2-depth, sparse depth by default, dense on request.
    const std::regex input_row(
        R"(\| RGB \+ (sparse|dense) depth \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \|)");
    std::ifstream in(std::string(OFFNET_SOURCE_DIR) + "/tests/fixtures/spec/offnet_ablation_tables.md");
    std::stringstream text;
    text << in.rdbuf();
    const std::string tables = text.str();
    const ModelInfo depth = architecture_info("offnet-b2-depth");
    EXPECT_EQ(depth.second_input, SecondInput::Depth);
    EXPECT_EQ(depth.second_channels, 1);
    EXPECT_TRUE(depth.sparse_depth_by_default);
    int input_rows = 0;
    for (auto it = std::sregex_iterator(tables.begin(), tables.end(), input_row); it != std::sregex_iterator(); ++it) {
        const std::smatch& m = *it;
        const bool dense = m[1] == "dense";
        SCOPED_TRACE(std::string(m[1]));
        const std::optional<PaperRow>& got = dense ? depth.dense_depth_paper_row : depth.paper_row;
        ASSERT_TRUE(got.has_value());
        EXPECT_DOUBLE_EQ(got->accuracy, std::stod(m[2]));
        EXPECT_DOUBLE_EQ(got->precision, std::stod(m[3]));
        EXPECT_DOUBLE_EQ(got->recall, std::stod(m[4]));
        EXPECT_DOUBLE_EQ(got->f_score, std::stod(m[5]));
        EXPECT_DOUBLE_EQ(got->iou, std::stod(m[6]));
        ++input_rows;
    }
    EXPECT_EQ(input_rows, 2) << "the spec's input table has an RGB + sparse and an RGB + dense depth row";
    // Another encoder's variants are not the paper's: no row.
    EXPECT_FALSE(offnet_model_info(net_config_for_variant("b1-s2")).paper_row.has_value());
}
