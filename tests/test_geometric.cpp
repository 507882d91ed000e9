// Geometric freespace baseline: synthetic scenes from scripts/golden/make_synthetic_orfd.py (flat
// ground with a box; a full-width wall that cuts the ground behind it off) and a real ORFD frame.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include "offnet/evaluation.hpp"
#include "offnet/geometric.hpp"
#include "offnet/orfd_dataset.hpp"
#include "offnet/sensor_ref.hpp"
#include "support/eval_test_util.hpp"

using namespace offnet;
using offnet_test::expect_error;
using offnet_test::make_synthetic;

namespace {

struct Scene {
    Tensor depth, normals;
    CameraIntrinsics intr;
    OrfdCalib calib;
    ImageU8 gt;
};

Scene load_scene(const OrfdFrame& f, bool shift_cy) {
    Scene s;
    s.depth = read_depth_png(f.dense_depth, 256.0f);
    s.calib = read_orfd_calib(f.calib);
    s.intr = s.calib.intrinsics();
    s.normals = sne_normals_ref(s.depth, s.intr, shift_cy);
    if (!f.gt.empty() && std::ifstream(f.gt)) s.gt = read_rgb(f.gt);
    return s;
}

// Fraction of pixels with gt colour (blue channel) == value that are traversable.
double traversable_fraction(const GeometricResult& r, const ImageU8& gt, uint8_t blue,
                            const Tensor* depth_nonzero = nullptr) {
    size_t n = 0, t = 0;
    for (size_t p = 0; p < r.class_map.size(); ++p) {
        if (gt.data[3 * p + 2] != blue) continue;
        if (depth_nonzero && !(depth_nonzero->data[p] > 0)) continue;
        ++n;
        t += r.class_map[p];
    }
    return n ? static_cast<double>(t) / n : -1.0;
}

}  // namespace

TEST(Geometric, GroundTraversableBoxNot) {
    const std::string root = make_synthetic("geo_box", "--width 320 --height 180 --frames 2 --seed 5 --splits testing");
    if (root.empty()) OFFNET_GOLDEN_SKIP() << "python3 with numpy + cv2 not available";
    for (const auto& f : list_orfd_frames(root, "testing")) {
        // Synthetic fx == fy and true cy: no SNE cy shift, so the normals are exact.
        const Scene s = load_scene(f, false);
        const GeometricResult r = geometric_freespace(s.depth, s.normals, s.intr);
        ASSERT_TRUE(r.plane.found);
        // The true plane: camera 1.6 m above the ground, up = R * (0, 0, 1) (car z up).
        const double up[3] = {s.calib.RT[2], s.calib.RT[6], s.calib.RT[10]};
        const double dot = r.plane.n[0] * up[0] + r.plane.n[1] * up[1] + r.plane.n[2] * up[2];
        EXPECT_GT(dot, std::cos(0.5 * 3.14159265 / 180));  // within 0.5 degrees
        EXPECT_NEAR(r.plane.d, 1.6, 0.02);
        const double ground = traversable_fraction(r, s.gt, 255);
        const double box = traversable_fraction(r, s.gt, 0, &s.depth);  // box: black with depth
        std::printf("%s: reachable ground %.4f traversable, box %.4f\n", f.timestamp.c_str(), ground, box);
        EXPECT_GT(ground, 0.97);
        EXPECT_LT(box, 0.01);
        // Score consistent with the class map; adapter to the network's output size.
        for (size_t p = 0; p < r.class_map.size(); ++p) ASSERT_EQ(r.class_map[p] == 1, r.score[p] >= 0.5f) << p;
        const auto small = class_map_at(r.class_map, r.width, r.height, 80, 44);
        ASSERT_EQ(small.size(), 80u * 44u);
        const Metrics m = compute_metrics(score_frame(small, 80, 44, s.gt, Protocol::Official));
        std::printf("  official protocol: F %.4f IoU %.4f\n", m.f_score, m.iou);
        EXPECT_GT(m.iou, 0.9);
        // Deterministic: the same input and seed give the same plane and map.
        const GeometricResult again = geometric_freespace(s.depth, s.normals, s.intr);
        EXPECT_EQ(again.class_map, r.class_map);
        EXPECT_EQ(again.plane.d, r.plane.d);
    }
}

TEST(Geometric, GroundBehindFullWidthWallIsNotConnected) {
    const std::string root =
        make_synthetic("geo_wall", "--width 320 --height 180 --frames 1 --seed 2 --wall --splits testing");
    if (root.empty()) OFFNET_GOLDEN_SKIP() << "python3 with numpy + cv2 not available";
    const OrfdFrame f = list_orfd_frames(root, "testing").at(0);
    const Scene s = load_scene(f, false);
    const GeometricResult r = geometric_freespace(s.depth, s.normals, s.intr);
    ASSERT_TRUE(r.plane.found);
    const double front = traversable_fraction(r, s.gt, 255);
    const double behind = traversable_fraction(r, s.gt, 128);  // grey: ground behind the wall
    ASSERT_GE(behind, 0.0) << "scene has no ground behind the wall";
    // The ground behind is flat and on the plane (score says candidate) but not connected.
    size_t behind_candidates = 0;
    for (size_t p = 0; p < r.score.size(); ++p)
        if (s.gt.data[3 * p + 2] == 128 && r.score[p] > 0.0f) ++behind_candidates;
    std::printf("front %.4f traversable, behind wall %.4f (%zu candidates there)\n", front, behind, behind_candidates);
    EXPECT_GT(front, 0.97);
    EXPECT_EQ(behind, 0.0);
    EXPECT_GT(behind_candidates, 100u);
}

TEST(Geometric, RealOrfdFrameIsPlausible) {
    const std::string seq = offnet_test::data_path("orfd-examples/y0613_1242");
    const OrfdFrame f = list_orfd_frames(seq, "", kOrfdInferParts).at(0);
    const Scene s = load_scene(f, true);  // the normals the network would get (cy - 8)
    const GeometricResult r = geometric_freespace(s.depth, s.normals, s.intr);
    ASSERT_TRUE(r.plane.found);
    // Bottom-centre region: bottom 20% rows, middle 30% columns, where depth exists.
    const int W = r.width, H = r.height;
    size_t n = 0, t = 0, all = 0;
    for (int v = static_cast<int>(0.8 * H); v < H; ++v)
        for (int u = static_cast<int>(0.35 * W); u < static_cast<int>(0.65 * W); ++u) {
            const size_t p = static_cast<size_t>(v) * W + u;
            if (!(s.depth.data[p] > 0)) continue;
            ++n;
            t += r.class_map[p];
        }
    for (uint8_t c : r.class_map) all += c;
    const double frac = n ? static_cast<double>(t) / n : 0.0;
    std::printf("real frame %s: plane n = (%.3f, %.3f, %.3f), d = %.3f m, %zu inliers; "
                "bottom-centre traversable %.3f of %zu px with depth; whole image %.3f\n",
                f.timestamp.c_str(), r.plane.n[0], r.plane.n[1], r.plane.n[2], r.plane.d, r.plane.inliers, frac, n,
                static_cast<double>(all) / r.class_map.size());
    EXPECT_GT(-r.plane.n[1], 0.9);  // roughly up
    EXPECT_GT(r.plane.d, 0.8);      // camera height, metres (car-mounted)
    EXPECT_LT(r.plane.d, 3.0);
    EXPECT_GT(frac, 0.5);
    // The demo-layout picture of this result, for a look (build/eval_synth/).
    std::filesystem::create_directories(std::string(OFFNET_BINARY_DIR) + "/eval_synth");
    std::vector<uint8_t> mask(r.class_map.size());
    for (size_t p = 0; p < mask.size(); ++p) mask[p] = r.class_map[p] ? 255 : 0;
    ImageU8 mask_im{W, H, 1, mask};
    const ImageU8 ov = overlay_picture(read_rgb(f.image), normals_to_rgb_image(s.normals), mask_im);
    write_image(std::string(OFFNET_BINARY_DIR) + "/eval_synth/real_geometric_overlay.png", ov);
    // Against the published demo picture of this very frame: the normals panel agrees (SNE
    // reference + panel scaling); the demo's RGB panel has red and blue swapped (the published
    // code cv2.imwrite()s an RGB array), ours keeps true colours, so compare it swapped.
    const ImageU8 demo = read_rgb(seq + "/official_demo_output.png");
    ASSERT_EQ(demo.width, ov.width);
    ASSERT_EQ(demo.height, ov.height);
    double normals_diff = 0, rgb_diff_swapped = 0;
    for (int y = 0; y < ov.height; ++y)
        for (int x = 0; x < 640; ++x)
            for (int c = 0; c < 3; ++c) {
                const size_t left = 3 * (static_cast<size_t>(y) * ov.width + x);
                const size_t mid = left + 3 * 640;
                normals_diff += std::abs(ov.data[mid + c] - demo.data[mid + c]);
                rgb_diff_swapped += std::abs(ov.data[left + 2 - c] - demo.data[left + c]);
            }
    normals_diff /= 640.0 * 360 * 3;
    rgb_diff_swapped /= 640.0 * 360 * 3;
    std::printf("vs official_demo_output.png: normals panel mean |diff| %.3f, RGB panel (R/B "
                "swapped) %.3f (of 255)\n",
                normals_diff, rgb_diff_swapped);
    EXPECT_LT(normals_diff, 0.5);
    EXPECT_LT(rgb_diff_swapped, 0.5);
}

TEST(Geometric, BadInputs) {
    const Tensor depth({4, 6}, 1.0f);
    const CameraIntrinsics k{100, 100, 3, 2};
    expect_error([&] { geometric_freespace(depth, Tensor({3, 4, 5}), k); }, {"3 x 4 x 6"});
    expect_error([&] { geometric_freespace(Tensor({4}), Tensor({3, 4, 6}), k); }, {"H x W depth"});
    GeometricParams bad;
    bad.max_angle_deg = 0;
    expect_error([&] { geometric_freespace(depth, Tensor({3, 4, 6}), k, bad); }, {"max_angle_deg"});
    Tensor neg = depth;
    neg.data[3] = -1;
    expect_error([&] { fit_ground_plane(neg, k); }, {"finite and >= 0"});
    // No depth at all: no plane, nothing traversable (not an error).
    const GeometricResult r = geometric_freespace(Tensor({4, 6}), Tensor({3, 4, 6}), k);
    EXPECT_FALSE(r.plane.found);
    EXPECT_EQ(r.class_map, std::vector<uint8_t>(24, 0));
    expect_error([] { class_map_at({1, 0}, 2, 2, 1, 1); }, {"2 x 2"});
}
