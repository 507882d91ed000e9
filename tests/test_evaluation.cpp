// Evaluation (spec section 5): metrics, labels, both scoring protocols on hand-counted images,
// prediction outputs, the ORFD folder walker, and agreement with scripts/golden/orfd_metrics.py.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include "support/golden_skip.hpp"

#include "offnet/evaluation.hpp"
#include "offnet/orfd_dataset.hpp"
#include "reference/io/json_reader.hpp"
#include "support/eval_test_util.hpp"

using namespace offnet;

namespace offnet {
// gtest prints a Confusion as its matrix.
void PrintTo(const Confusion& c, std::ostream* os) { *os << to_string(c); }
}  // namespace offnet
using offnet_test::expect_error;
using offnet_test::make_synthetic;
using offnet_test::solid_rgb;

namespace {

// gt picture from a 0/1 grid, with varied colours per class to exercise the blue > 200 rule:
// label 1 pixels alternate white / pure blue (0, 0, 201); label 0 alternate black, grey (128),
// pure red (255, 0, 0) and blue 200 (not > 200).
ImageU8 gt_from_grid(const std::vector<std::vector<int>>& grid) {
    const int h = static_cast<int>(grid.size()), w = static_cast<int>(grid[0].size());
    ImageU8 im = solid_rgb(w, h, 0, 0, 0);
    const uint8_t ones[2][3] = {{255, 255, 255}, {0, 0, 201}};
    const uint8_t zeros[4][3] = {{0, 0, 0}, {128, 128, 128}, {255, 0, 0}, {200, 200, 200}};
    int k1 = 0, k0 = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const uint8_t* c = grid[y][x] ? ones[k1++ % 2] : zeros[k0++ % 4];
            for (int ch = 0; ch < 3; ++ch) im.data[3 * (y * w + x) + ch] = c[ch];
        }
    return im;
}

}  // namespace

// ---------------------------------------------------------------- metrics

TEST(Metrics, HandBuiltConfusion) {
    const Metrics m = compute_metrics({50, 10, 5, 35});  // tn fp fn tp
    const double p = 35.0 / 45.0, r = 35.0 / 40.0;
    EXPECT_DOUBLE_EQ(m.accuracy, 85.0 / 100.0);
    EXPECT_DOUBLE_EQ(m.precision, p);
    EXPECT_DOUBLE_EQ(m.recall, r);
    EXPECT_DOUBLE_EQ(m.f_score, 2 * (r * p) / (r + p));
    EXPECT_DOUBLE_EQ(m.iou, 35.0 / 50.0);
    const Metrics perfect = compute_metrics({3, 0, 0, 7});
    EXPECT_EQ(perfect.accuracy, 1.0);
    EXPECT_EQ(perfect.f_score, 1.0);
    EXPECT_EQ(perfect.iou, 1.0);
}

TEST(Metrics, ZeroDenominatorsGiveZero) {
    const Metrics empty = compute_metrics({});
    EXPECT_EQ(empty.accuracy, 0.0);
    EXPECT_EQ(empty.precision, 0.0);
    EXPECT_EQ(empty.recall, 0.0);
    EXPECT_EQ(empty.f_score, 0.0);
    EXPECT_EQ(empty.iou, 0.0);
    // Nothing predicted traversable (NumPy: precision = 0/0 = NaN): all class-1 metrics 0.
    const Metrics none_pred = compute_metrics({10, 0, 5, 0});
    EXPECT_DOUBLE_EQ(none_pred.accuracy, 10.0 / 15.0);
    EXPECT_EQ(none_pred.precision, 0.0);
    EXPECT_EQ(none_pred.recall, 0.0);
    EXPECT_EQ(none_pred.f_score, 0.0);
    EXPECT_EQ(none_pred.iou, 0.0);
    // No traversable ground truth but predictions: recall 0/0 -> 0, precision 0.
    const Metrics no_gt = compute_metrics({10, 4, 0, 0});
    EXPECT_EQ(no_gt.precision, 0.0);
    EXPECT_EQ(no_gt.recall, 0.0);
    EXPECT_EQ(no_gt.iou, 0.0);
    // Only true negatives: accuracy 1, the rest 0 (no NaN anywhere).
    const Metrics only_tn = compute_metrics({9, 0, 0, 0});
    EXPECT_EQ(only_tn.accuracy, 1.0);
    EXPECT_EQ(only_tn.f_score, 0.0);
    EXPECT_FALSE(std::isnan(only_tn.iou));
}

TEST(Metrics, ConfusionAdds) {
    Confusion a{1, 2, 3, 4};
    const Confusion b{10, 20, 30, 40};
    EXPECT_EQ(a + b, (Confusion{11, 22, 33, 44}));
    a += b;
    EXPECT_EQ(a.total(), 110u);
    // Exact or refused: a count, or the total of the four, past 2^64 is an Error, not a wrap.
    const uint64_t big = uint64_t(1) << 62;
    Confusion c{big, big, big, 0};
    const Confusion last_quarter{0, 0, 0, big}, three_quarters{3 * big, 0, 0, 0}, half{big, 0, 0, 0};
    EXPECT_THROW(c += last_quarter, Error) << "the total would be 2^64";
    EXPECT_EQ(c, (Confusion{big, big, big, 0})) << "a refused sum leaves the matrix as it was";
    EXPECT_THROW(c += three_quarters, Error);
    Confusion d{big, 0, 0, 0};
    EXPECT_NO_THROW(d += half);
    EXPECT_EQ(d.tn, uint64_t(1) << 63);
}

// ---------------------------------------------------------------- labels and scoring

TEST(LabelFromGt, BlueChannelAbove200) {
    const ImageU8 gt = gt_from_grid({{1, 0, 1, 0}, {0, 0, 0, 1}});
    EXPECT_EQ(label_from_gt(gt), (std::vector<uint8_t>{1, 0, 1, 0, 0, 0, 0, 1}));
    EXPECT_EQ(label_from_gt(solid_rgb(2, 1, 255, 255, 255)), (std::vector<uint8_t>{1, 1}));
    EXPECT_EQ(label_from_gt(solid_rgb(2, 1, 128, 128, 128)), (std::vector<uint8_t>{0, 0}));
    EXPECT_EQ(label_from_gt(solid_rgb(2, 1, 0, 0, 0)), (std::vector<uint8_t>{0, 0}));
    ImageU8 grey1 = solid_rgb(2, 2, 9, 9, 9);
    grey1.channels = 1;
    grey1.data.resize(4);
    expect_error([&] { label_from_gt(grey1); }, {"3-channel"});
}

// A 4x4 label and a 2x2 prediction, counted by hand (OpenCV nearest: 4 -> 2 samples rows/cols
// 0 and 2; 2 -> 4 repeats each value twice).
//   label          pred (2x2 -> 4x4)     official label (4 -> 2 -> 4)
//   1 1 0 0        1 1 1 1               1 1 0 0
//   0 1 0 0        1 1 1 1               1 1 0 0
//   1 1 1 1        0 0 1 1               1 1 1 1
//   0 0 1 0        0 0 1 1               1 1 1 1
TEST(ScoreFrame, BothProtocolsOnHandCountedImage) {
    const ImageU8 gt = gt_from_grid({{1, 1, 0, 0}, {0, 1, 0, 0}, {1, 1, 1, 1}, {0, 0, 1, 0}});
    const std::vector<uint8_t> pred = {1, 1, 0, 1};
    // Official: rows 0-1 tp 4 fp 4; rows 2-3 fn 4 tp 4.
    EXPECT_EQ(score_frame(pred, 2, 2, gt, Protocol::Official), (Confusion{0, 4, 4, 8}));
    // Full: row0 tp2 fp2; row1 tp1 fp3; row2 fn2 tp2; row3 tn2 fp1 tp1.
    EXPECT_EQ(score_frame(pred, 2, 2, gt, Protocol::Full), (Confusion{2, 6, 2, 6}));
    // Prediction at full size (the label plus one false positive): both protocols agree.
    const std::vector<uint8_t> full = {1, 1, 0, 0, 0, 1, 0, 0, 1, 1, 1, 1, 0, 0, 1, 1};
    EXPECT_EQ(score_frame(full, 4, 4, gt, Protocol::Full), (Confusion{7, 1, 0, 8}));
    EXPECT_EQ(score_frame(full, 4, 4, gt, Protocol::Official), (Confusion{7, 1, 0, 8}));
}

TEST(ScoreFrame, NonIntegerRatioLikeOrfd) {
    // 8 x 5 gt, 4 x 2 prediction: nearest maps row y -> floor(y * 2 / 5) = 0 0 0 1 1 and
    // back 2 -> 5 rows: floor(y * 5 / 2) = 0, 2. Label row 2 is all 1, others 0: the official
    // detour samples label rows 0 and 2, so its upscaled label has rows 3-4 = 1.
    std::vector<std::vector<int>> grid(5, std::vector<int>(8, 0));
    grid[2] = std::vector<int>(8, 1);
    const ImageU8 gt = gt_from_grid(grid);
    const std::vector<uint8_t> pred(8, 1);  // all traversable
    EXPECT_EQ(score_frame(pred, 4, 2, gt, Protocol::Official), (Confusion{0, 24, 0, 16}));
    EXPECT_EQ(score_frame(pred, 4, 2, gt, Protocol::Full), (Confusion{0, 32, 0, 8}));
}

TEST(ScoreFrame, BadInputs) {
    const ImageU8 gt = solid_rgb(4, 4, 255, 255, 255);
    expect_error([&] { score_frame({1, 0, 1}, 2, 2, gt, Protocol::Official); }, {"h4 x w4", "got 3"});
    expect_error([&] { score_frame({1, 0, 2, 0}, 2, 2, gt, Protocol::Full); }, {"0 or 1", "got 2"});
    expect_error([&] { score_frame({1, 0, 1, 0}, 2, 2, ImageU8{}, Protocol::Full); }, {"non-empty"});
}

// ---------------------------------------------------------------- prediction outputs

TEST(PredictionOutputs, ClassMapAndProbabilityPicture) {
    // Logits 1 x 2 x 2 x 2: p = [0.5, 1, ~0, 0.5]; ties -> class 0.
    const Tensor logits({1, 2, 2, 2}, {0, 0, 100, 0, /*class 1:*/ 0, 100, 0, 0});
    const Prediction p = prediction_from_logits(logits);
    EXPECT_EQ(p.w4, 2);
    EXPECT_EQ(p.h4, 2);
    EXPECT_EQ(p.class_map, (std::vector<uint8_t>{0, 1, 0, 0}));
    EXPECT_EQ(p.probability[0], 0.5f);
    EXPECT_EQ(p.probability[1], 1.0f);
    EXPECT_LT(p.probability[2], 1e-30f);
    // floor(255 * (p - min) / (max - min)): 127, 255, 0, 127.
    const ImageU8 same = probability_picture(p.probability, 2, 2, 2, 2);
    EXPECT_EQ(same.channels, 1);
    EXPECT_EQ(same.data, (std::vector<uint8_t>{127, 255, 0, 127}));
    // INTER_LINEAR to 4 x 4: corners keep the source corners (half-pixel centres, clamped).
    const ImageU8 big = probability_picture(p.probability, 2, 2, 4, 4);
    ASSERT_EQ(big.width, 4);
    ASSERT_EQ(big.height, 4);
    EXPECT_EQ(big.data[0], 127);
    EXPECT_EQ(big.data[3], 255);
    EXPECT_EQ(big.data[12], 0);
    EXPECT_EQ(big.data[15], 127);
    // A constant map (max == min) is all 0, not NaN garbage.
    const ImageU8 flat = probability_picture({0.3f, 0.3f, 0.3f, 0.3f}, 2, 2, 3, 3);
    EXPECT_EQ(flat.data, std::vector<uint8_t>(9, 0));
    expect_error([] { prediction_from_logits(Tensor({1, 3, 2, 2})); }, {"1 x 2 x h4 x w4"});
    expect_error([] { probability_picture({0.1f}, 2, 2, 4, 4); }, {"h4 x w4"});
}

TEST(PredictionOutputs, ClassMaskAndOverlayLayout) {
    const ImageU8 mask = class_mask_picture({0, 1, 1, 0}, 2, 2, 4, 2);
    EXPECT_EQ(mask.data, (std::vector<uint8_t>{0, 0, 255, 255, 255, 255, 0, 0}));
    // Overlay: W x H RGB -> three (W/2) x (H/2) panels side by side (1280x720 -> 1920x360).
    const ImageU8 rgb = solid_rgb(16, 8, 200, 100, 50);
    const ImageU8 normals = solid_rgb(16, 8, 128, 128, 0);
    ImageU8 full_mask = class_mask_picture({1, 1, 1, 1}, 2, 2, 16, 8);
    const ImageU8 ov = overlay_picture(rgb, normals, full_mask);
    ASSERT_EQ(ov.width, 24);
    ASSERT_EQ(ov.height, 4);
    auto px = [&](int x, int y, int c) { return ov.data[3 * (y * ov.width + x) + c]; };
    EXPECT_EQ(px(0, 0, 0), 200);  // RGB panel
    EXPECT_EQ(px(8, 1, 1), 128);  // normals panel
    EXPECT_EQ(px(8, 1, 2), 0);
    EXPECT_EQ(px(16, 2, 0), 0);  // freespace panel: opaque (0, 128, 0)
    EXPECT_EQ(px(23, 3, 1), 128);
    const ImageU8 half = overlay_picture(rgb, normals, full_mask, 0.5f);
    EXPECT_EQ(half.data[3 * 16 + 0], 100);  // 0.5 * 200 + 0.5 * 0
    EXPECT_EQ(half.data[3 * 16 + 1], 114);  // 0.5 * 100 + 0.5 * 128
    expect_error([&] { overlay_picture(rgb, normals, rgb); }, {"mask", "1 channel"});
    // The bundled demo is 1920 x 360: three 640 x 360 panels of a 1280 x 720 frame.
    const ImageU8 demo_size =
        overlay_picture(solid_rgb(1280, 720, 1, 2, 3), normals, class_mask_picture({0}, 1, 1, 1, 1));
    EXPECT_EQ(demo_size.width, 1920);
    EXPECT_EQ(demo_size.height, 360);
    const std::string out = offnet_test::scratch("overlay.png");
    write_image(out, ov);
    const cv::Mat back = cv::imread(out, cv::IMREAD_COLOR);
    ASSERT_FALSE(back.empty());
    EXPECT_EQ(back.at<cv::Vec3b>(0, 0)[2], 200);  // stored BGR: red last
    expect_error([&] { write_image(offnet_test::scratch("no_dir/x.png"), ov); }, {"no_dir/x.png"});
}

// ---------------------------------------------------------------- ORFD dataset walker

TEST(OrfdDataset, ListsSplitsAndSequences) {
    const std::string root = make_synthetic("walk", "--width 64 --height 40 --sequences 2 --frames 3 --seed 1");
    if (root.empty()) OFFNET_GOLDEN_SKIP() << "python3 with numpy + cv2 not available";
    const auto frames = list_orfd_frames(root, "testing");
    ASSERT_EQ(frames.size(), 6u);
    EXPECT_EQ(frames[0].sequence, "synth_00");
    EXPECT_EQ(frames[3].sequence, "synth_01");
    EXPECT_EQ(frames[0].split, "testing");
    for (size_t i = 0; i < frames.size(); ++i) {
        EXPECT_TRUE(frames[i].complete()) << frames[i].timestamp;
        if (i % 3) {
            EXPECT_LT(frames[i - 1].timestamp, frames[i].timestamp);
        }
    }
    EXPECT_EQ(frames[0].gt, root + "/testing/synth_00/gt_image/" + frames[0].timestamp + "_fillcolor.png");
    EXPECT_EQ(frames[0].lidar, root + "/testing/synth_00/lidar_data/" + frames[0].timestamp + ".bin");
    EXPECT_NO_THROW(require_complete(frames));
    // A sequence folder works as PATH (split ignored), with or without a trailing slash.
    const auto seq = list_orfd_frames(root + "/training/synth_01/", "ignored");
    ASSERT_EQ(seq.size(), 3u);
    EXPECT_EQ(seq[0].sequence, "synth_01");
    EXPECT_EQ(seq[0].split, "");
    // The bundled real frames (no gt there): complete for inference, incomplete for eval.
    const std::string real = offnet_test::data_path("orfd-examples/y0613_1242");
    EXPECT_EQ(incomplete_frames(list_orfd_frames(real, "testing", kOrfdInferParts)).size(), 0u);
    EXPECT_EQ(incomplete_frames(list_orfd_frames(real, "testing")).size(), 6u);
}

TEST(OrfdDataset, ReportsMissingFilesAndEmptySplits) {
    const std::string root =
        make_synthetic("walk_missing",
                       "--width 48 --height 32 --frames 2 --missing gt_image,calib --empty-split validation");
    if (root.empty()) OFFNET_GOLDEN_SKIP() << "python3 with numpy + cv2 not available";
    const auto frames = list_orfd_frames(root, "training");
    ASSERT_EQ(frames.size(), 2u);
    ASSERT_EQ(frames[0].missing.size(), 2u);
    EXPECT_EQ(frames[0].missing[0], frames[0].calib);
    EXPECT_EQ(frames[0].missing[1], frames[0].gt);
    EXPECT_TRUE(frames[1].complete());
    EXPECT_EQ(incomplete_frames(frames).size(), 1u);
    expect_error([&] { require_complete(frames); }, {"1 of 2", frames[0].gt, frames[0].calib});
    // Lidar is not required by default; asked for, it is present.
    EXPECT_TRUE(list_orfd_frames(root, "training", kOrfdLidar)[0].complete());
    expect_error([&] { list_orfd_frames(root, "validation"); }, {root + "/validation", "empty"});
    std::filesystem::remove_all(root + "/testing");
    expect_error([&] { list_orfd_frames(root, "testing"); }, {root + "/testing", "no split folder"});
    expect_error([&] { list_orfd_frames(root, "train"); }, {"unknown split 'train'"});
    expect_error([&] { list_orfd_frames(root + "/nope", "testing"); }, {root + "/nope", "no such folder"});
    std::filesystem::create_directories(root + "/training/empty_seq/image_data");
    std::filesystem::remove_all(root + "/training/synth_00");
    expect_error([&] { list_orfd_frames(root, "training"); }, {"no frames"});
}

// ---------------------------------------------------------------- agreement with the script

TEST(Evaluation, MatchesIndependentScriptBothProtocols) {
    // 320 x 180 frames, network 320 x 160 -> predictions at 80 x 40 (a non-integer row ratio,
    // like ORFD's 720 -> 176).
    const std::string root = make_synthetic("metrics", "--width 320 --height 180 --sequences 2 --frames 2 --seed 7");
    if (root.empty()) OFFNET_GOLDEN_SKIP() << "python3 with numpy + cv2 not available";
    const int w4 = 80, h4 = 40;
    const std::string pred_dir = std::string(OFFNET_BINARY_DIR) + "/eval_synth/metrics_pred";
    std::filesystem::remove_all(pred_dir);
    std::filesystem::create_directories(pred_dir);
    Confusion official, full;
    int k = 0;
    for (const auto& f : list_orfd_frames(root, "testing")) {
        ASSERT_TRUE(f.complete());
        const ImageU8 gt = read_rgb(f.gt);
        // A plausible imperfect prediction: the label shrunk with INTER_AREA, thresholded at a
        // frame-dependent level, with a block flipped.
        const std::vector<uint8_t> label = label_from_gt(gt);
        cv::Mat lab(gt.height, gt.width, CV_8UC1, const_cast<uint8_t*>(label.data())), small;
        cv::resize(lab * 255, small, cv::Size(w4, h4), 0, 0, cv::INTER_AREA);
        std::vector<uint8_t> pred(static_cast<size_t>(w4) * h4);
        for (int y = 0; y < h4; ++y)
            for (int x = 0; x < w4; ++x) {
                uint8_t c = small.at<uint8_t>(y, x) > 60 + 40 * k ? 1 : 0;
                if (x >= 10 * k && x < 10 * k + 12 && y >= 25 && y < 33) c ^= 1;
                pred[static_cast<size_t>(y) * w4 + x] = c;
            }
        write_image(pred_dir + "/" + f.timestamp + ".png", class_mask_picture(pred, w4, h4, w4, h4));
        official += score_frame(pred, w4, h4, gt, Protocol::Official);
        full += score_frame(pred, w4, h4, gt, Protocol::Full);
        ++k;
    }
    ASSERT_EQ(k, 4);
    EXPECT_NE(official, full);  // the protocols really differ here
    const std::string json_path = pred_dir + "/../metrics.json";
    ASSERT_TRUE(offnet_test::run_script("orfd_metrics.py", "--pred " + pred_dir + " --gt " + root +
                                                               "/testing --protocol both --json " + json_path +
                                                               " > /dev/null"));
    std::ifstream in(json_path);
    std::stringstream ss;
    ss << in.rdbuf();
    const json::Value doc = json::parse(ss.str(), json_path);
    auto number = [](const json::Value* v) { return std::strtod(v->text.c_str(), nullptr); };
    for (const auto& [name, conf] : {std::pair<std::string, Confusion>{"official", official}, {"full", full}}) {
        const json::Value* p = doc.find(name);
        ASSERT_NE(p, nullptr) << name;
        const json::Value* c = p->find("confusion");
        ASSERT_NE(c, nullptr);
        EXPECT_EQ(c->items[0].items[0].integer, static_cast<int64_t>(conf.tn)) << name;
        EXPECT_EQ(c->items[0].items[1].integer, static_cast<int64_t>(conf.fp)) << name;
        EXPECT_EQ(c->items[1].items[0].integer, static_cast<int64_t>(conf.fn)) << name;
        EXPECT_EQ(c->items[1].items[1].integer, static_cast<int64_t>(conf.tp)) << name;
        const Metrics m = compute_metrics(conf);
        EXPECT_NEAR(number(p->find("accuracy")), m.accuracy, 1e-9) << name;
        EXPECT_NEAR(number(p->find("precision")), m.precision, 1e-9) << name;
        EXPECT_NEAR(number(p->find("recall")), m.recall, 1e-9) << name;
        EXPECT_NEAR(number(p->find("f_score")), m.f_score, 1e-9) << name;
        EXPECT_NEAR(number(p->find("iou")), m.iou, 1e-9) << name;
        std::printf("%s: acc %.4f pre %.4f rec %.4f F %.4f IoU %.4f\n", name.c_str(), m.accuracy, m.precision, m.recall,
                    m.f_score, m.iou);
    }
}
