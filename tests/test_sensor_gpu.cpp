// Sensor-pipeline shaders against their CPU references (reference/ops), on the bundled KITTI and
// ORFD data and on synthetic scenes, with Vulkan validation on. Agreement figures are printed.
//
// The bar of each quantity is what the Vulkan spec's precision rules (the "Precision and
// Operation of SPIR-V Instructions" table) let any conformant driver reproduce, not what lavapipe
// happens to give: add, subtract and multiply are correctly rounded, and `precise` forbids their
// contraction into FMAs; division may be 2.5 ULP off, sqrt is bounded through inversesqrt
// (2 ULP), and sin, cos and atan only loosely (2^-11 absolute, 4096 ULP).
// - Sparse depth: bit for bit. Products and sums only, the pixel-deciding quotients corrected to
//   the correctly rounded value (portable_div), the nearest point chosen by an integer atomic.
//   The *DoNotDependOnTheDriversDivision tests run each such shader with its division 2 ULP off.
// - Dense depth: bit for bit (integer edge tests choose the triangle; the barycentric quotient
//   is correctly rounded by portable_div).
// - Network inputs: the RGB resize bit for bit (OpenCV's integer fixed point, then v / 255
//   correctly rounded); the normals resize 1e-5, the bar the network input asks of sn (the
//   host's weight table, then add/mul only, with no division or transcendental).
// - SNE normals: every decision exact (the fallbacks, the sign of each component: sin, cos and
//   atan come from shaders/include/portable_math.glsl, add/mul only, and cos/sin of phi from an
//   exact difference), so fallback pixels match exactly. The values pass through a chain of about
//   ten divisions and a sqrt per neighbour (2.5 ULP each allowed), then atan and cos, which the
//   portable polynomials compute within ~2 ULP of libm: |diff| <= 1e-4 on >= 99.9% of pixels,
//   where a ratio near a pole of atan or a tiny sz amplifies those ULPs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include "host/ops/gpu_ops.hpp"
#include "host/ops/sensor_ops.hpp"
#include "offnet/error.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/network.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "support/compare.hpp"
#include "support/sensor_test_util.hpp"

using namespace offnet;
using offnet_test::data_path;
using offnet_test::scratch;
using offnet_test::compare_normals;
using offnet_test::NormalsDiff;

namespace {

const char* kOrfdFrames[] = {"1623721491895", "1623721491991", "1623721492091",
                             "1623721492191", "1623721492290", "1623721492790"};
const char* kKittiFrames[] = {"000000", "000001", "000002"};
const std::string kOrfdDir = "orfd-examples/y0613_1242/";

std::string kitti(const std::string& dir, const std::string& id, const std::string& ext) {
    return data_path("kitti-object/training/" + dir + "/" + id + ext);
}

// A bundled KITTI frame's scan and its projection at the image's size.
struct KittiScan {
    int width = 0, height = 0;
    PointCloud points;
    ProjectionParams projection;
};
KittiScan kitti_scan(const char* id) {
    const ImageU8 img = read_rgb(kitti("image_2", id, ".png"));
    return {img.width, img.height, read_lidar_bin(kitti("velodyne", id, ".bin"), 4),
            kitti_projection(read_kitti_calib(kitti("calib", id, ".txt")), img.width, img.height)};
}

size_t bit_mismatches(const Tensor& a, const Tensor& b) {
    EXPECT_EQ(a.shape, b.shape);
    size_t n = 0;
    for (size_t i = 0; i < std::min(a.data.size(), b.data.size()); ++i)
        n += std::memcmp(&a.data[i], &b.data[i], 4) != 0;
    return n;
}

// sloppy_division: the shader's test twin whose driver division is 2 ULP off
// (KernelTuning::perturb = "division"); the twin must be the one that ran.
void use_sloppy_division(vk::CommandSequence& s, bool sloppy) {
    if (!sloppy) return;
    KernelTuning t = s.tuning();
    t.perturb = "division";
    s.set_tuning(t);
}
void expect_ran_sloppy(const vk::CommandSequence& s, bool sloppy, const std::string& shader) {
    if (sloppy) {
        EXPECT_TRUE(s.dispatched_variant(shader + "_sloppy_division")) << s.dispatched_variants_str();
    }
}

Tensor gpu_sparse(const PointCloud& pc, const ProjectionParams& pp, bool sloppy_division = false) {
    gpu::Gpu& g = test::test_gpu();
    gpu::PointBuffer pts = gpu::point_buffer(g, static_cast<uint32_t>(std::max<size_t>(pc.size(), 1)), "points");
    gpu::upload_points(pc, pts);
    gpu::GpuTensor keys = gpu::empty(g, {pp.height, pp.width}, "keys");
    gpu::GpuTensor sparse = gpu::empty(g, {pp.height, pp.width}, "sparse");
    gpu::run_now(g, [&](vk::CommandSequence& s) {
        use_sloppy_division(s, sloppy_division);
        gpu::point_projection(s, pp, pts, keys, sparse);
        expect_ran_sloppy(s, sloppy_division, "point_projection");
    });
    return gpu::download(sparse);
}

Tensor gpu_rasterize(const Triangulation& tri, int w, int h, bool sloppy_division = false) {
    gpu::Gpu& g = test::test_gpu();
    gpu::TriangleBuffer tb =
        gpu::triangle_buffer(g, static_cast<uint32_t>(std::max<size_t>(tri.triangles.size(), 1)), "tris");
    gpu::upload_triangles(tri, tb);
    gpu::GpuTensor owner = gpu::empty(g, {h, w}, "owner");
    gpu::GpuTensor dense = gpu::empty(g, {h, w}, "dense");
    gpu::run_now(g, [&](vk::CommandSequence& s) {
        use_sloppy_division(s, sloppy_division);
        gpu::depth_rasterize(s, tb, owner, dense);
        expect_ran_sloppy(s, sloppy_division, "depth_rasterize");
    });
    return gpu::download(dense);
}

Tensor gpu_sne(const Tensor& depth, CameraIntrinsics k, bool shift, SneOptions o = {}) {
    gpu::Gpu& g = test::test_gpu();
    gpu::GpuTensor d = gpu::upload(g, depth, "depth");
    gpu::GpuTensor n = gpu::empty(g, {3, depth.dim(0), depth.dim(1)}, "normals");
    gpu::run_now(g, [&](vk::CommandSequence& s) { gpu::sne_normals(s, d, k, shift, n, o); });
    return gpu::download(n);
}

// The four SNE option combinations, default (published conv2d, no mask) first.
const SneOptions kSneModes[] = {{SneGradient::Conv2d, false},
                                {SneGradient::TwoTap, false},
                                {SneGradient::Conv2d, true},
                                {SneGradient::TwoTap, true}};
std::string mode_name(SneOptions o) {
    return std::string(o.gradient == SneGradient::Conv2d ? "conv2d" : "two-tap") +
           (o.mask_nonpositive_y ? "+mask-y" : "");
}

Tensor gpu_prepare_rgb(const ImageU8& img, int w, int h, bool sloppy_division = false) {
    gpu::Gpu& g = test::test_gpu();
    gpu::RgbSource src = gpu::rgb_source(g, img.width, img.height, w, h, false, "rgb");
    gpu::upload_rgb(img.data.data(), img.data.size(), src);
    gpu::GpuTensor out = gpu::empty(g, {1, 3, h, w}, "rgb_out");
    gpu::run_now(g, [&](vk::CommandSequence& s) {
        use_sloppy_division(s, sloppy_division);
        gpu::prepare_rgb(s, src, out);
        expect_ran_sloppy(s, sloppy_division, "prepare_rgb");
    });
    return gpu::download(out);
}

// Depth of a tilted plane and of a box standing on the ground plane, for a pinhole camera.
struct Scene {
    int w = 320, h = 240;
    float f = 500, cx = 160.5f, cy = 120.5f;
};
Tensor tilted_plane(const Scene& s) {
    Tensor z({s.h, s.w});
    for (int v = 0; v < s.h; ++v)
        for (int u = 0; u < s.w; ++u) {
            const double rx = (u - s.cx) / s.f, ry = (v - s.cy) / s.f;
            z.data[v * s.w + u] = static_cast<float>(-10.0 / (0.5 * rx + 0.3 * ry - 1.0));
        }
    return z;
}
Tensor box_on_ground(const Scene& s) {
    Tensor z({s.h, s.w});
    for (int v = 0; v < s.h; ++v)
        for (int u = 0; u < s.w; ++u) {
            const double rx = (u - s.cx) / s.f, ry = (v - s.cy) / s.f;
            double best = 0;
            if (ry > 0 && 1.5 / ry < 60) best = 1.5 / ry;
            if (rx * 8 >= 2 && rx * 8 <= 4 && ry * 8 >= 0 && ry * 8 <= 1.5 && (best == 0 || 8 < best)) best = 8;
            z.data[v * s.w + u] = static_cast<float>(best);
        }
    return z;
}

}  // namespace

// ================================================================== projection

TEST(GpuProjection, KittiSparseDepthIsPixelIdentical) {
    for (const char* id : kKittiFrames) {
        const KittiScan k = kitti_scan(id);
        const PointCloud& pc = k.points;
        const Tensor want = sparse_depth(project_points(pc, k.projection), k.width, k.height);
        const Tensor got = gpu_sparse(pc, k.projection);
        size_t filled = 0;
        for (float d : want.data) filled += d != 0;
        const size_t diff = bit_mismatches(got, want);
        std::printf("  KITTI %s: %zu points, %zu sparse pixels, %zu pixels differ\n", id, pc.size(), filled, diff);
        EXPECT_EQ(diff, 0u) << id;
        EXPECT_GT(filled, 10000u) << id;
    }
}

// The pixel of a point is round-half-even(su / s): a decision taken on a quotient, and the Vulkan
// spec lets a driver's division be 2.5 ULP off, so a point near a pixel border could land one
// pixel over. The shader's portable_div corrects the driver's quotient to the correctly rounded
// one; the test variant with the division put 2 ULP off (KernelTuning::perturb = "division") must
// still give the CPU's sparse depth bit for bit. Control: on these frames, some quotients are
// within 2 ULP of a rounding border (so an uncorrected sloppy division would move their pixel).
float nudged(float q, int ulps) {
    uint32_t bits;
    std::memcpy(&bits, &q, sizeof bits);
    bits += static_cast<uint32_t>(ulps);
    std::memcpy(&q, &bits, sizeof q);
    return q;
}
TEST(GpuProjection, PixelsDoNotDependOnTheDriversDivision) {
    size_t near_a_border = 0;
    for (const char* id : kKittiFrames) {
        const KittiScan k = kitti_scan(id);
        const PointCloud& pc = k.points;
        const ProjectionParams& pp = k.projection;
        const Tensor want = sparse_depth(project_points(pc, pp), k.width, k.height);
        EXPECT_EQ(bit_mismatches(gpu_sparse(pc, pp, true), want), 0u) << id;
        // The control, in the reference's float32 order (no FMA: this file is built without -mfma).
        const float* M = pp.M;
        for (size_t i = 0; i < pc.size(); ++i) {
            const float x = pc.xyz[3 * i], y = pc.xyz[3 * i + 1], z = pc.xyz[3 * i + 2];
            const float s = ((M[8] * x + M[9] * y) + M[10] * z) + M[11];
            if (!(s > 0)) continue;
            for (int row = 0; row < 2; ++row) {
                const float num = ((M[4 * row] * x + M[4 * row + 1] * y) + M[4 * row + 2] * z) + M[4 * row + 3];
                const float q = num / s;
                if (!(std::fabs(q) < 1e4f)) continue;
                near_a_border += std::nearbyint(nudged(q, 2)) != std::nearbyint(q) ||
                                 std::nearbyint(nudged(q, -2)) != std::nearbyint(q);
            }
        }
    }
    std::printf("  %zu quotients within 2 ULP of a rounding border\n", near_a_border);
    EXPECT_GT(near_a_border, 0u) << "the frames exercise no border: the test shows nothing";
}

TEST(GpuProjection, OrfdSyntheticScanIsPixelIdentical) {
    const OrfdCalib c = read_orfd_calib(data_path(kOrfdDir + "calib/1623721491895.txt"));
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> xy(-40.0f, 40.0f), zz(-3.0f, 5.0f);
    PointCloud pc;
    for (int i = 0; i < 200000; ++i) pc.xyz.insert(pc.xyz.end(), {xy(rng), xy(rng), zz(rng)});
    // Coincident points with different depths: the smallest must win on both sides.
    for (int i = 0; i < 2000; ++i) {
        const float* p = &pc.xyz[3 * i];
        pc.xyz.insert(pc.xyz.end(), {p[0] * 1.5f, p[1] * 1.5f, p[2] * 1.5f});
    }
    const ProjectionParams pp = orfd_projection(c);
    const Tensor want = sparse_depth(project_points(pc, pp), 1280, 720);
    const Tensor got = gpu_sparse(pc, pp);
    size_t filled = 0;
    for (float d : want.data) filled += d != 0;
    const size_t diff = bit_mismatches(got, want);
    std::printf("  ORFD synthetic: %zu points, %zu sparse pixels, %zu pixels differ\n", pc.size(), filled, diff);
    EXPECT_EQ(diff, 0u);
    EXPECT_GT(filled, 10000u);
}

TEST(GpuProjection, FiltersAndEmptyScan) {
    ProjectionParams p{{10, 0, 5, 0, 0, 10, 5, 0, 0, 0, 1, 0}, {1, 0, 0, 0}, 8, 6};
    PointCloud pc;
    pc.xyz = {0.1f,  0.0f, 1.0f, 0.1f,  0.0f, 2.0f, 0.1f,  0.0f, -1.0f,
              -0.1f, 0.0f, 1.0f, 0.35f, 0.0f, 1.0f, 0.45f, 0.0f, 1.0f};
    EXPECT_EQ(bit_mismatches(gpu_sparse(pc, p), sparse_depth(project_points(pc, p), 8, 6)), 0u);
    const Tensor empty = gpu_sparse(PointCloud{}, p);
    EXPECT_TRUE(std::all_of(empty.data.begin(), empty.data.end(), [](float x) { return x == 0; }));
    gpu::PointBuffer small = gpu::point_buffer(test::test_gpu(), 2, "small");
    EXPECT_THROW(gpu::upload_points(pc, small), Error);
}

// ================================================================== dense depth

TEST(GpuRasterize, KittiDenseDepthMatchesReference) {
    for (const char* id : kKittiFrames) {
        const KittiScan k = kitti_scan(id);
        const int W = k.width, H = k.height;
        const ProjectedPoints pts = project_points(k.points, k.projection);
        const Triangulation tri = delaunay_triangulate(pts, W, H);
        const Tensor want = rasterize_triangulation(tri, W, H);
        const Tensor got = gpu_rasterize(tri, W, H);
        double max_diff = 0;
        for (size_t i = 0; i < want.data.size(); ++i)
            max_diff = std::max(max_diff, (double)std::fabs(got.data[i] - want.data[i]));
        const size_t diff = bit_mismatches(got, want);
        std::printf("  KITTI %s: %zu triangles, %zu pixels differ in bits, max |diff| %.3g m\n", id,
                    tri.triangles.size(), diff, max_diff);
        EXPECT_EQ(diff, 0u) << id;
    }
}

// The interpolated depth is a quotient: the shader corrects the driver's (2.5 ULP allowed) to the
// correctly rounded one, so its test twin with the division 2 ULP off still gives the CPU's
// depth bit for bit. Uncorrected, every nonzero value would differ (a 2 ULP step changes the bits).
TEST(GpuRasterize, DenseDepthDoesNotDependOnTheDriversDivision) {
    const KittiScan k = kitti_scan(kKittiFrames[0]);
    const Triangulation tri = delaunay_triangulate(project_points(k.points, k.projection), k.width, k.height);
    const Tensor want = rasterize_triangulation(tri, k.width, k.height);
    EXPECT_EQ(bit_mismatches(gpu_rasterize(tri, k.width, k.height, true), want), 0u);
    EXPECT_GT(std::count_if(want.data.begin(), want.data.end(), [](float d) { return d != 0; }), 10000);
}

TEST(GpuRasterize, SharedEdgesPlaneAndEmpty) {
    Triangulation tri;
    tri.px = {0, 4, 4, 0};
    tri.py = {0, 0, 4, 4};
    tri.depth = {1, 2, 3, 4};
    tri.triangles = {{0, 1, 2}, {0, 2, 3}};
    EXPECT_EQ(bit_mismatches(gpu_rasterize(tri, 5, 5), rasterize_triangulation(tri, 5, 5)), 0u);
    // Random points with planar depth (the "tilted plane" through the dense path).
    ProjectedPoints pts;
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> ux(0, 199), vy(0, 119);
    for (int i = 0; i < 1500; ++i) {
        const int u = ux(rng), v = vy(rng);
        pts.u.push_back(u), pts.v.push_back(v), pts.source.push_back(i);
        pts.depth.push_back(5.0f + 0.03f * u - 0.02f * v);
    }
    const Triangulation t2 = delaunay_triangulate(pts, 200, 120);
    const Tensor got = gpu_rasterize(t2, 200, 120);
    EXPECT_EQ(bit_mismatches(got, rasterize_triangulation(t2, 200, 120)), 0u);
    double max_err = 0;
    for (int v = 0; v < 120; ++v)
        for (int u = 0; u < 200; ++u)
            if (got.data[v * 200 + u] != 0)
                max_err = std::max(max_err, std::fabs(got.data[v * 200 + u] - (5.0 + 0.03 * u - 0.02 * v)));
    EXPECT_LT(max_err, 1e-5);
    const Tensor none = gpu_rasterize(Triangulation{}, 7, 3);
    EXPECT_TRUE(std::all_of(none.data.begin(), none.data.end(), [](float x) { return x == 0; }));
}

// ================================================================== SNE
// The shader's arithmetic is the reference's (precise, same order); atan/sin/cos are the portable
// polynomials and the divisions the driver's (the bar: this file's header), so results differ by
// a few float ULPs in most pixels and more where atan's argument is large or sz is tiny.
// Required: |diff| <= 1e-4 on >= 99.9% of pixels and identical fallback pixels, in every option
// combination (SneOptions) and in both variants (sne_normals_vec4 where H*W % 4 == 0: ORFD
// frames; sne_normals otherwise: KITTI).

TEST(GpuSne, OrfdAndKittiRoadMatchReferenceAndPytorch) {
    const bool torch = offnet_test::python_has("numpy torch cv2");
    struct Case {
        std::string name, depth_png, args;
        Tensor z;
        CameraIntrinsics k;
        bool shift;
        SneOptions o;
        bool golden;  // also against make_sne_golden.py
    };
    std::vector<Case> cases;
    for (const char* ts : kOrfdFrames) {
        const std::string dpng = data_path(kOrfdDir + "dense_depth/" + ts + ".png"),
                          cal = data_path(kOrfdDir + "calib/" + ts + ".txt");
        cases.push_back({std::string("ORFD ") + ts,
                         dpng,
                         "--scale 256 --orfd-calib " + cal,
                         read_depth_png(dpng, 256.0f),
                         read_orfd_calib(cal).intrinsics(),
                         true,
                         {},
                         true});
    }
    cases.push_back(cases.back());  // 1623721492790, where conv2d and two-tap differ (against the CPU only)
    cases.back().name += " two-tap";
    cases.back().o.gradient = SneGradient::TwoTap;
    cases.back().golden = false;
    {
        const std::string dpng = data_path("kitti-road-sne/depth_u16.png");
        const CameraIntrinsics k = read_kitti_calib(data_path("kitti-road-sne/calib.txt")).intrinsics();
        char buf[200];
        std::snprintf(buf, sizeof buf, "--scale 1000 --fx %.9g --fy %.9g --cx %.9g --cy %.9g --no-shift-cy", k.fx, k.fy,
                      k.cx, k.cy);
        const Tensor z = read_depth_png(dpng, 1000.0f);
        for (const SneOptions& o : kSneModes)  // golden for the default and SNE-RoadSeg's original (mask-y)
            cases.push_back({"KITTI road " + mode_name(o), dpng,
                             std::string(buf) + (o.mask_nonpositive_y ? " --mask-y" : ""), z, k, false, o,
                             o.gradient == SneGradient::Conv2d});
    }
    for (const Case& c : cases) {
        const Tensor got = gpu_sne(c.z, c.k, c.shift, c.o);
        const Tensor ref = sne_normals_ref(c.z, c.k, c.shift, c.o);
        const NormalsDiff d = compare_normals(got, ref, 1e-4f);
        size_t exact = got.data.size() - bit_mismatches(got, ref);
        std::printf("  SNE %s vs CPU: %.5f%% px within 1e-4, max |diff| %.3g, %.3f%% values bit-equal, fallback "
                    "mismatches %zu\n",
                    c.name.c_str(), 100.0 * d.within / d.pixels, d.max_abs, 100.0 * exact / got.data.size(),
                    d.fallback_mismatch);
        EXPECT_GE(double(d.within) / d.pixels, 0.999) << c.name;
        EXPECT_EQ(d.fallback_mismatch, 0u) << c.name;
        if (!torch || !c.golden) continue;
        const std::string out = scratch("sne_gpu_golden.npy");
        ASSERT_TRUE(
            offnet_test::run_script("make_sne_golden.py", "--depth " + c.depth_png + " " + c.args + " --out " + out));
        const NormalsDiff t = compare_normals(got, load_npy(out), 1e-4f);
        std::printf("  SNE %s vs PyTorch: %.5f%% px within 1e-4, max |diff| %.3g, fallback mismatches %zu\n",
                    c.name.c_str(), 100.0 * t.within / t.pixels, t.max_abs, t.fallback_mismatch);
        EXPECT_GE(double(t.within) / t.pixels, 0.999) << c.name;
        EXPECT_EQ(t.fallback_mismatch, 0u) << c.name;
    }
    if (!torch) OFFNET_GOLDEN_SKIP() << "/usr/bin/python3 lacks numpy/torch/cv2: PyTorch half skipped";
}

TEST(GpuSne, HolesTiesAndBorders) {
    const Tensor z = offnet_test::depth_with_holes_and_ties();  // 61 x 83: the per-pixel variant
    Tensor z4({60, 82});                                        // 60 x 82 (H*W % 4 == 0): the vec4 variant
    for (int v = 0; v < 60; ++v)
        for (int u = 0; u < 82; ++u) z4.data[v * 82 + u] = z.data[v * 83 + u];
    const CameraIntrinsics k{500.0f, 480.0f, 40.3f, 29.7f};  // cy mid-image: mask-y masks the upper half
    const Tensor* inputs[] = {&z, &z4};
    for (const Tensor* t : inputs)
        for (const SneOptions& o : kSneModes)
            for (bool shift : {true, false}) {
                const NormalsDiff d =
                    compare_normals(gpu_sne(*t, k, shift, o), sne_normals_ref(*t, k, shift, o), 1e-4f);
                EXPECT_GE(double(d.within) / d.pixels, 0.999) << mode_name(o) << " " << t->shape_str();
                EXPECT_EQ(d.fallback_mismatch, 0u) << mode_name(o) << " " << t->shape_str();
            }
    for (const SneOptions& o : kSneModes) {
        const Tensor allzero = gpu_sne(Tensor({3, 4}, 0.0f), {1, 1, 0, 0}, true, o);
        for (int p = 0; p < 12; ++p) EXPECT_EQ(allzero.data[24 + p], -1.0f) << mode_name(o);
        EXPECT_EQ(bit_mismatches(gpu_sne(Tensor({1, 1}, 2.0f), {1, 1, 0, 0}, false, o),
                                 sne_normals_ref(Tensor({1, 1}, 2.0f), {1, 1, 0, 0}, false, o)),
                  0u)
            << mode_name(o);
    }
    EXPECT_EQ(test::test_gpu().ctx.validation_message_count(), 0u);
}

TEST(GpuSne, TiltedPlaneAndBoxOnGround) {
    const Scene s;
    const CameraIntrinsics k{s.f, s.f, s.cx, s.cy};
    const Tensor n = gpu_sne(tilted_plane(s), k, false);
    const double len = std::sqrt(0.25 + 0.09 + 1.0);
    const double expect[3] = {-0.5 / len, -0.3 / len, 1.0 / len};
    const size_t plane = static_cast<size_t>(s.w) * s.h;
    double max_err = 0;
    for (int v = 1; v + 1 < s.h; ++v)
        for (int u = 1; u + 1 < s.w; ++u)
            for (int c = 0; c < 3; ++c)
                max_err = std::max(max_err, std::fabs(n.data[c * plane + v * s.w + u] - expect[c]));
    std::printf("  tilted plane (GPU): max |n - n_true| over interior %.2e\n", max_err);
    EXPECT_LT(max_err, 1e-3);
    const Tensor box = box_on_ground(s);
    const NormalsDiff d = compare_normals(gpu_sne(box, k, false), sne_normals_ref(box, k, false), 1e-4f);
    std::printf("  box on ground (GPU vs CPU): %.4f%% px within 1e-4, fallback mismatches %zu\n",
                100.0 * d.within / d.pixels, d.fallback_mismatch);
    EXPECT_GE(double(d.within) / d.pixels, 0.999);
    EXPECT_EQ(d.fallback_mismatch, 0u);
}

// ================================================================== network inputs

TEST(GpuPrepare, RgbReproducesOpenCvFixedPoint) {
    const ImageU8 img = read_rgb(data_path(kOrfdDir + "image_data/1623721491895.png"));
    const Tensor got = gpu_prepare_rgb(img, 1280, 704);
    EXPECT_EQ(bit_mismatches(got, prepare_rgb(img, 1280, 704)), 0u);
    // Random images, down and up, odd sizes (prepare_rgb needs multiples of 32 for its output).
    std::mt19937 rng(5);
    std::uniform_int_distribution<int> byte(0, 255);
    const int sizes[][4] = {
        {37, 23, 64, 32}, {1242, 375, 640, 192}, {40, 30, 96, 64}, {1281, 719, 1280, 704}, {64, 64, 32, 32}};
    for (const auto& sz : sizes) {
        ImageU8 r{sz[0], sz[1], 3, {}};
        r.data.resize(size_t(sz[0]) * sz[1] * 3);
        for (auto& b : r.data) b = static_cast<uint8_t>(byte(rng));
        const size_t diff = bit_mismatches(gpu_prepare_rgb(r, sz[2], sz[3]), prepare_rgb(r, sz[2], sz[3]));
        std::printf("  prepare_rgb %dx%d -> %dx%d: %zu values differ from cv::resize\n", sz[0], sz[1], sz[2], sz[3],
                    diff);
        EXPECT_EQ(diff, 0u);
    }
}

// v / 255 correctly rounded whatever the driver's division: the test twin with the division 2 ULP
// off reproduces cv::resize + / 255 bit for bit (uncorrected, every value but 0 would differ).
TEST(GpuPrepare, RgbDoesNotDependOnTheDriversDivision) {
    const ImageU8 img = read_rgb(data_path(kOrfdDir + "image_data/1623721491895.png"));
    EXPECT_EQ(bit_mismatches(gpu_prepare_rgb(img, 1280, 704, true), prepare_rgb(img, 1280, 704)), 0u);
}

TEST(GpuPrepare, NormalsResizeWithinFloatRounding) {
    const std::string ts = kOrfdFrames[0];
    const Tensor normals = sne_normals_ref(read_depth_png(data_path(kOrfdDir + "dense_depth/" + ts + ".png"), 256.0f),
                                           read_orfd_calib(data_path(kOrfdDir + "calib/" + ts + ".txt")).intrinsics());
    gpu::Gpu& g = test::test_gpu();
    gpu::GpuTensor in = gpu::upload(g, normals, "n");
    for (auto [w, h] : {std::pair<int, int>{1280, 704}, {640, 352}, {1344, 768}}) {
        gpu::GpuTensor out = gpu::empty(g, {1, 3, h, w}, "sn");
        const Tensor want = resize_normals(normals, w, h);
        // The generic resize_bilinear (float32 source positions in the shader): measured, not required.
        gpu::run_now(g, [&](vk::CommandSequence& s) { gpu::resize_bilinear(s, {3, 720, 1280, h, w}, in, out); });
        Tensor got = gpu::download(out);
        double generic = 0;
        for (size_t i = 0; i < got.data.size(); ++i)
            generic = std::max(generic, (double)std::fabs(got.data[i] - want.data[i]));
        const gpu::ResizeTable table = gpu::resize_table(g, 1280, 720, w, h, "sn_table");
        gpu::run_now(g, [&](vk::CommandSequence& s) { gpu::resize_normals(s, in, 3, table, out); });
        got = gpu::download(out);
        double m = 0;
        for (size_t i = 0; i < got.data.size(); ++i) m = std::max(m, (double)std::fabs(got.data[i] - want.data[i]));
        std::printf("  normals resize 1280x720 -> %dx%d: max |GPU - cv::resize| %.3g (%zu values not bit-equal); "
                    "generic resize_bilinear %.3g\n",
                    w, h, m, bit_mismatches(got, want), generic);
        EXPECT_LE(m, 1e-5);
    }
}

// ================================================================== the whole frame

namespace {
void expect_stage(const char* what, const Tensor& got, const Tensor& want, double tol, const std::string& frame) {
    ASSERT_EQ(got.shape, want.shape) << what << " " << frame;
    double m = 0;
    for (size_t i = 0; i < got.data.size(); ++i) m = std::max(m, (double)std::fabs(got.data[i] - want.data[i]));
    const size_t diff = bit_mismatches(got, want);
    std::printf("  %s %s: max |GPU - CPU| %.3g, %zu of %zu values not bit-equal\n", frame.c_str(), what, m, diff,
                got.data.size());
    EXPECT_LE(m, tol) << what << " " << frame;
}
}  // namespace

namespace {
// The frame pipeline's config for KITTI object frame `id` (its calib) and image.
FrameConfig kitti_frame_config(const char* id, const ImageU8& img, int net_w, int net_h) {
    const KittiCalib cal = read_kitti_calib(kitti("calib", id, ".txt"));
    FrameConfig cfg;
    cfg.width = img.width, cfg.height = img.height;
    cfg.intrinsics = cal.intrinsics();
    cfg.shift_cy_by_8 = false;
    cfg.projection = kitti_projection(cal, img.width, img.height);
    cfg.net_width = net_w, cfg.net_height = net_h;
    return cfg;
}
}  // namespace

TEST(GpuFramePipeline, KittiLidarFramesMatchCpuTwinStageByStage) {
    const ImageU8 first = read_rgb(kitti("image_2", "000000", ".png"));
    std::unique_ptr<FramePipeline> gpu_pipe;
    for (const char* id : kKittiFrames) {
        const ImageU8 img = read_rgb(kitti("image_2", id, ".png"));
        const FrameConfig cfg = kitti_frame_config(id, img, 640, 192);
        const PointCloud pc = read_lidar_bin(kitti("velodyne", id, ".bin"), 4);
        FrameInputs in;
        in.lidar = &pc;
        in.rgb = &img;
        const FrameResults want = CpuFramePipeline(cfg).run(in);
        FramePipeline pipe(test::test_engine(), cfg);
        const FrameResults got = pipe.run(in);
        const FrameResults again = pipe.run(in);  // replayed, not re-recorded
        EXPECT_EQ(pipe.recordings(), 2) << id;
        EXPECT_EQ(bit_mismatches(again.normals, got.normals), 0u) << id;
        expect_stage("sparse", got.sparse, want.sparse, 0, id);
        expect_stage("dense", got.dense, want.dense, 0, id);
        const NormalsDiff d = compare_normals(got.normals, want.normals, 1e-4f);
        std::printf("  %s normals: %.4f%% px within 1e-4 of the CPU twin, max %.3g, fallback mismatches %zu\n", id,
                    100.0 * d.within / d.pixels, d.max_abs, d.fallback_mismatch);
        EXPECT_GE(double(d.within) / d.pixels, 0.999) << id;
        EXPECT_EQ(d.fallback_mismatch, 0u) << id;
        expect_stage("sn", got.sn, want.sn, 1e-4, id);
        expect_stage("rgb", got.rgb, want.rgb, 0, id);
        std::printf("  %s GPU stages:", id);
        for (const auto& s : got.stage_times) std::printf(" %s %.1f ms;", s.stage.c_str(), s.ms);
        std::printf("\n");
        EXPECT_GE(got.stage_times.size(), 5u);
    }
}

TEST(GpuFramePipeline, MixedLidarAndDenseFramesWithChangingImageSizes) {
    // LiDAR, then dense depth with an image of another size (the rgb source is reallocated),
    // then LiDAR again: the project sequence (which prepares rgb for LiDAR frames) must not
    // replay against the freed rgb source (validation would report a destroyed buffer), and
    // every rgb must equal the CPU's. Then a degenerate scan (no triangle) and a real one again.
    const char* id = kKittiFrames[0];
    const ImageU8 img = read_rgb(kitti("image_2", id, ".png"));
    const FrameConfig cfg = kitti_frame_config(id, img, 320, 96);
    const PointCloud pc = read_lidar_bin(kitti("velodyne", id, ".bin"), 4);
    ImageU8 small;  // a second image size: the top-left 640x200 of the frame
    small.width = 640, small.height = 200, small.channels = 3;
    for (int y = 0; y < small.height; ++y)
        for (int x = 0; x < small.width * 3; ++x) small.data.push_back(img.data[size_t(y) * img.width * 3 + x]);
    FramePipeline pipe(test::test_engine(), cfg);
    const CpuFramePipeline cpu(cfg);
    FrameInputs lidar_in;
    lidar_in.lidar = &pc;
    lidar_in.rgb = &img;
    const FrameResults first = pipe.run(lidar_in);
    expect_stage("rgb (LiDAR, full image)", first.rgb, cpu.run(lidar_in).rgb, 0, id);
    FrameInputs dense_in;
    dense_in.dense_depth = &first.dense;
    dense_in.rgb = &small;
    expect_stage("rgb (dense, small image)", pipe.run(dense_in).rgb, cpu.run(dense_in).rgb, 0, id);
    lidar_in.rgb = &small;
    expect_stage("rgb (LiDAR, small image)", pipe.run(lidar_in).rgb, cpu.run(lidar_in).rgb, 0, id);
    // A scan on two pixels only (49 copies of one point and one other): no triangle, all-zero
    // dense depth, as SciPy (which raises "initial simplex is flat") leaves it.
    PointCloud line;
    for (int i = 0; i < 49; ++i) line.xyz.insert(line.xyz.end(), {10.0f, 0.0f, -1.0f});
    line.xyz.insert(line.xyz.end(), {12.0f, 1.0f, -1.0f});
    FrameInputs line_in;
    line_in.lidar = &line;
    line_in.rgb = &img;
    const FrameResults flat = pipe.run(line_in);
    EXPECT_EQ(*std::max_element(flat.dense.data.begin(), flat.dense.data.end()), 0.0f);
    expect_stage("dense after a degenerate scan", pipe.run(lidar_in).dense, first.dense, 0, id);
    EXPECT_EQ(test::test_gpu().ctx.validation_message_count(), 0u);
}

TEST(GpuFramePipeline, OrfdDenseDepthFramesAndReplay) {
    FrameConfig cfg;
    const std::string ts0 = kOrfdFrames[0];
    cfg.intrinsics = read_orfd_calib(data_path(kOrfdDir + "calib/" + ts0 + ".txt")).intrinsics();
    cfg.net_width = 1280, cfg.net_height = 704;
    FramePipeline pipe(test::test_engine(), cfg);
    const CpuFramePipeline cpu(cfg);
    for (const char* ts : {kOrfdFrames[0], kOrfdFrames[5]}) {
        const Tensor depth = read_depth_png(data_path(kOrfdDir + "dense_depth/" + ts + ".png"), 256.0f);
        const ImageU8 img = read_rgb(data_path(kOrfdDir + "image_data/" + ts + ".png"));
        FrameInputs in;
        in.dense_depth = &depth;
        in.rgb = &img;
        const FrameResults got = pipe.run(in), want = cpu.run(in);
        EXPECT_TRUE(got.sparse.data.empty());
        EXPECT_EQ(bit_mismatches(got.dense, depth), 0u);
        const NormalsDiff d = compare_normals(got.normals, want.normals, 1e-4f);
        EXPECT_GE(double(d.within) / d.pixels, 0.999) << ts;
        EXPECT_EQ(d.fallback_mismatch, 0u) << ts;
        expect_stage("sn", got.sn, want.sn, 1e-4, ts);
        expect_stage("rgb", got.rgb, want.rgb, 0, ts);
    }
    EXPECT_EQ(pipe.recordings(), 1);
    // Bad input: wrong depth size, both inputs, no input.
    const Tensor small({10, 10});
    FrameInputs bad;
    bad.dense_depth = &small;
    EXPECT_THROW(pipe.run(bad), Error);
    EXPECT_THROW(pipe.run(FrameInputs{}), Error);
    FrameConfig odd = cfg;
    odd.net_width = 1000;
    EXPECT_THROW(FramePipeline(test::test_engine(), odd), Error);
}
