// CPU references of the sensor pipeline against independent goldens (NumPy/SciPy/PyTorch/
// OpenCV-Python scripts run at test time), against a naive IEEE evaluation, and on synthetic
// scenes with known answers.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "tests/sensor_test_util.hpp"

using namespace offnet;
using offnet_test::data_path;
using offnet_test::scratch;
using offnet_test::compare_normals;
using offnet_test::NormalsDiff;

namespace {

const char* kOrfdFrames[] = {"1623721491895", "1623721491991", "1623721492091",
                             "1623721492191", "1623721492290", "1623721492790"};
const char* kKittiFrames[] = {"000000", "000001", "000002"};

std::string kitti(const std::string& dir, const std::string& id, const std::string& ext) {
    return data_path("kitti-object/training/" + dir + "/" + id + ext);
}

// ------------------------------------------------------------------ naive IEEE SNE
// The spec's formula evaluated directly with IEEE propagation (no special cases), to check
// that the explicit branches of sne_normals_ref reproduce it bit for bit.
Tensor sne_ieee(const Tensor& Zt, CameraIntrinsics k, bool shift) {
    const int h = static_cast<int>(Zt.dim(0)), w = static_cast<int>(Zt.dim(1));
    const float cy = shift ? k.cy - 8.0f : k.cy;
    auto Z = [&](int v, int u) { return (v < 0 || v >= h || u < 0 || u >= w) ? 0.0f : Zt.data[v * w + u]; };
    auto X = [&](int v, int u) { return (v < 0 || v >= h || u < 0 || u >= w) ? 0.0f : (Z(v, u) * (u - k.cx)) / k.fx; };
    auto Y = [&](int v, int u) { return (v < 0 || v >= h || u < 0 || u >= w) ? 0.0f : (Z(v, u) * (v - cy)) / k.fx; };
    auto D = [&](int v, int u) { return (v < 0 || v >= h || u < 0 || u >= w) ? 0.0f : 1.0f / Z(v, u); };
    auto nan0 = [](float x) { return std::isnan(x) ? 0.0f : x; };
    Tensor out({3, h, w});
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            const float nx_t = (D(v, u + 1) - D(v, u - 1)) * k.fx;
            const float ny_t = (D(v + 1, u) - D(v - 1, u)) * k.fy;
            const float phi = std::atan(ny_t / nx_t) + 3.141592657f;
            const float a = std::cos(phi), b = std::sin(phi);
            float sx = 0, sy = 0, sz = 0;
            for (int dv = -1; dv <= 1; ++dv)
                for (int du = -1; du <= 1; ++du) {
                    if (!dv && !du) continue;
                    const float Xd = X(v, u) - X(v + dv, u + du), Yd = Y(v, u) - Y(v + dv, u + du);
                    const float Zd = Z(v, u) - Z(v + dv, u + du);
                    const float nz_i = (nx_t * Xd + ny_t * Yd) / Zd;
                    const float n = std::sqrt((nx_t * nx_t + ny_t * ny_t) + nz_i * nz_i);
                    sx += nan0(nx_t / n);
                    sy += nan0(ny_t / n);
                    sz += nan0(nz_i / n);
                }
            const float theta = -std::atan((sx * a + sy * b) / sz);
            float nx = std::sin(theta) * std::cos(phi), ny = std::sin(theta) * std::sin(phi), nz = std::cos(theta);
            if (std::isnan(nz)) nx = 0, ny = 0, nz = -1;
            if (ny > 0) nx = -nx, ny = -ny, nz = -nz;
            out.data[v * w + u] = nx;
            out.data[h * w + v * w + u] = ny;
            out.data[2 * h * w + v * w + u] = nz;
        }
    return out;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, 4) == 0; }

// ------------------------------------------------------------------ SNE comparison summary

}  // namespace

// ================================================================== projection

TEST(Projection, KittiMatchesNumpyFloat64) {
    if (!offnet_test::python_has("numpy scipy cv2")) GTEST_SKIP() << "/usr/bin/python3 lacks numpy/scipy/cv2";
    for (const char* id : kKittiFrames) {
        const std::string velo = kitti("velodyne", id, ".bin"), calib = kitti("calib", id, ".txt"),
                          image = kitti("image_2", id, ".png");
        const std::string golden = scratch(std::string("proj_") + id + ".npy");
        ASSERT_TRUE(offnet_test::run_script("make_depth_golden.py", "--velo " + velo + " --calib " + calib +
                                                                        " --image " + image + " --points-out " + golden));
        const ImageU8 img = read_rgb(image);
        const ProjectedPoints pts =
            project_points(read_lidar_bin(velo, 4), kitti_projection(read_kitti_calib(calib), img.width, img.height));
        const Tensor ref = load_npy(golden);  // N x (index, u, v, depth)
        std::map<int, size_t> ref_at;
        for (int64_t i = 0; i < ref.dim(0); ++i) ref_at[static_cast<int>(ref.data[4 * i])] = static_cast<size_t>(i);
        size_t only_cpp = 0, moved = 0, same = 0;
        double max_rel_depth = 0;
        for (size_t i = 0; i < pts.size(); ++i) {
            auto it = ref_at.find(pts.source[i]);
            if (it == ref_at.end()) { ++only_cpp; continue; }
            const float* r = &ref.data[4 * it->second];
            if (pts.u[i] != static_cast<int>(r[1]) || pts.v[i] != static_cast<int>(r[2])) ++moved;
            else ++same;
            max_rel_depth = std::max(max_rel_depth, std::fabs(pts.depth[i] - (double)r[3]) / r[3]);
            ref_at.erase(it);
        }
        const size_t only_ref = ref_at.size();
        std::printf("  KITTI %s: %zu kept (NumPy %lld); same pixel %zu, other pixel %zu, only C++ %zu, "
                    "only NumPy %zu; max relative depth diff %.2e\n",
                    id, pts.size(), (long long)ref.dim(0), same, moved, only_cpp, only_ref, max_rel_depth);
        // float32 vs float64 only changes points whose su/s or sv/s sits within float rounding of
        // a half-integer (or of the image border): expect at most 1 in 1000.
        EXPECT_LE(moved + only_cpp + only_ref, pts.size() / 1000 + 1) << id;
        EXPECT_LT(max_rel_depth, 1e-5) << id;
    }
}

TEST(Projection, OrfdMatchesStepwiseFloat64) {
    // No ORFD scan is bundled: a synthetic scan around the car, projected with the frame's calib,
    // against the spec's step-by-step float64 evaluation (lidar -> car -> camera -> pixel).
    const OrfdCalib c = read_orfd_calib(data_path("orfd-examples/y0613_1242/calib/1623721491895.txt"));
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> xy(-40.0f, 40.0f), zz(-3.0f, 5.0f);
    PointCloud pc;
    for (int i = 0; i < 200000; ++i) pc.xyz.insert(pc.xyz.end(), {xy(rng), xy(rng), zz(rng)});
    const ProjectedPoints pts = project_points(pc, orfd_projection(c));
    size_t ref_kept = 0, differ = 0;
    std::map<int, size_t> cpp_at;
    for (size_t i = 0; i < pts.size(); ++i) cpp_at[pts.source[i]] = i;
    for (size_t i = 0; i < pc.size(); ++i) {
        const double p[3] = {pc.xyz[3 * i], pc.xyz[3 * i + 1], pc.xyz[3 * i + 2]};
        double car[3], cam[3], s[3];
        for (int r = 0; r < 3; ++r)
            car[r] = c.lidar_R[3 * r] * p[0] + c.lidar_R[3 * r + 1] * p[1] + c.lidar_R[3 * r + 2] * p[2] + c.lidar_T[r];
        const bool keep_car = car[1] >= 0;
        for (int r = 0; r < 3; ++r)
            cam[r] = c.RT[4 * r] * car[0] + c.RT[4 * r + 1] * car[1] + c.RT[4 * r + 2] * car[2] + c.RT[4 * r + 3];
        for (int r = 0; r < 3; ++r) s[r] = c.K[3 * r] * cam[0] + c.K[3 * r + 1] * cam[1] + c.K[3 * r + 2] * cam[2];
        const double u = std::nearbyint(s[0] / s[2]) - 1, v = std::nearbyint(s[1] / s[2]) - 1;
        const bool keep = keep_car && s[2] > 0 && u >= 0 && u < 1280 && v >= 0 && v < 720;
        auto it = cpp_at.find(static_cast<int>(i));
        if (keep) ++ref_kept;
        if (keep != (it != cpp_at.end())) { ++differ; continue; }
        if (keep && (pts.u[it->second] != u || pts.v[it->second] != v)) ++differ;
    }
    std::printf("  ORFD synthetic: %zu of 200000 kept (float64 %zu), %zu differ in keep/pixel\n", pts.size(), ref_kept, differ);
    EXPECT_GT(ref_kept, 10000u);
    EXPECT_LE(differ, ref_kept / 1000 + 1);
}

TEST(Projection, FiltersAndSparseMinimum) {
    // Identity-like camera: M = K [I | 0] with fx = fy = 10, cx = cy = 5.
    ProjectionParams p{{10, 0, 5, 0, 0, 10, 5, 0, 0, 0, 1, 0}, {1, 0, 0, 0}, 8, 6};
    PointCloud pc;
    pc.xyz = {0.1f, 0.0f, 1.0f,    // su/s = 6 -> u = 5, v = 4 (5 - 1)
              0.1f, 0.0f, 2.0f,    // u = round(5.5) - 1 = 5 (half to even: 6 - 1)
              0.1f, 0.0f, -1.0f,   // s < 0: dropped
              -0.1f, 0.0f, 1.0f,   // keep_row x >= 0 fails: dropped
              0.35f, 0.0f, 1.0f,   // su/s = 8.5 -> 8 -> u = 7 (in range)
              0.45f, 0.0f, 1.0f};  // su/s = 9.5 -> 10 -> u = 9: out of range
    const ProjectedPoints pts = project_points(pc, p);
    ASSERT_EQ(pts.size(), 3u);
    EXPECT_EQ(pts.u, (std::vector<int>{5, 5, 7}));
    EXPECT_EQ(pts.v, (std::vector<int>{4, 4, 4}));
    EXPECT_EQ(pts.source, (std::vector<int>{0, 1, 4}));
    const Tensor sd = sparse_depth(pts, 8, 6);
    EXPECT_EQ(sd.data[4 * 8 + 5], 1.0f);  // min of 1 and 2
    EXPECT_EQ(sd.data[4 * 8 + 7], 1.0f);
    EXPECT_EQ(sd.data[0], 0.0f);
}

// ================================================================== dense depth

TEST(DenseDepth, RasterizeIsExactOnAPlaneAndDeterministic) {
    // Depth linear in (u, v) is reproduced exactly (up to float rounding) inside the hull.
    ProjectedPoints pts;
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> ux(0, 99), vy(0, 59);
    for (int i = 0; i < 400; ++i) {
        const int u = ux(rng), v = vy(rng);
        pts.u.push_back(u);
        pts.v.push_back(v);
        pts.depth.push_back(5.0f + 0.03f * u - 0.02f * v);
        pts.source.push_back(i);
    }
    const Triangulation tri = delaunay_triangulate(pts, 100, 60);
    const Tensor d = rasterize_triangulation(tri, 100, 60);
    size_t inside = 0;
    double max_err = 0;
    for (int v = 0; v < 60; ++v)
        for (int u = 0; u < 100; ++u) {
            const float got = d.data[v * 100 + u];
            if (got == 0) continue;
            ++inside;
            max_err = std::max(max_err, std::fabs(got - (5.0 + 0.03 * u - 0.02 * v)));
        }
    EXPECT_GT(inside, 5000u);
    EXPECT_LT(max_err, 1e-5);
    for (const auto& t : tri.triangles) EXPECT_TRUE(t[0] < t[1] && t[0] < t[2]);
    EXPECT_TRUE(std::is_sorted(tri.triangles.begin(), tri.triangles.end()));
    // Deterministic: the same input gives the same bits.
    EXPECT_EQ(rasterize_triangulation(delaunay_triangulate(pts, 100, 60), 100, 60).data, d.data);
}

TEST(DenseDepth, SharedEdgeOwnerAndCoincidentPoints) {
    // Square split into two triangles; the diagonal pixels belong to the lower-index triangle.
    Triangulation tri;
    tri.px = {0, 4, 4, 0};
    tri.py = {0, 0, 4, 4};
    tri.depth = {1, 2, 3, 4};
    tri.triangles = {{0, 1, 2}, {0, 2, 3}};
    const Tensor d = rasterize_triangulation(tri, 5, 5);
    // (2, 2) lies on the diagonal: triangle 0 interpolates a=(0,0)1, b=(4,0)2, c=(4,4)3 -> 2.
    EXPECT_FLOAT_EQ(d.data[2 * 5 + 2], 2.0f);
    EXPECT_FLOAT_EQ(d.data[0], 1.0f);
    EXPECT_FLOAT_EQ(d.data[4 * 5 + 0], 4.0f);
    // Coincident projected points: all are kept in px/py/depth, Qhull (Qc) takes one as the vertex,
    // as in SciPy: LinearNDInterpolator((v, u), depth) on these four points gives 5 at (0, 0) (the
    // first of the pair), and 2 when the pair is given the other way round.
    ProjectedPoints pts;
    pts.u = {0, 9, 0, 0};
    pts.v = {0, 0, 9, 0};
    pts.depth = {5, 1, 1, 2};
    pts.source = {0, 1, 2, 3};
    const Triangulation t2 = delaunay_triangulate(pts, 10, 10);
    ASSERT_EQ(t2.px.size(), 4u);
    ASSERT_EQ(t2.triangles.size(), 1u);
    EXPECT_FLOAT_EQ(rasterize_triangulation(t2, 10, 10).data[0], 5.0f);
    std::swap(pts.depth[0], pts.depth[3]);
    EXPECT_FLOAT_EQ(dense_depth(pts, 10, 10).data[0], 2.0f);
    std::swap(pts.depth[0], pts.depth[3]);
    // All collinear (SciPy: QhullError): no triangles, all zero; so is a single repeated pixel.
    ProjectedPoints line = pts;
    line.u = {0, 3, 6, 9};
    line.v = {1, 2, 3, 4};
    EXPECT_TRUE(delaunay_triangulate(line, 10, 10).triangles.empty());
    line.u = {2, 2, 2, 2};
    line.v = {3, 3, 3, 3};
    EXPECT_TRUE(delaunay_triangulate(line, 10, 10).triangles.empty());
    // Too few points: nothing to interpolate, all zero.
    pts.u.resize(2), pts.v.resize(2), pts.depth.resize(2), pts.source.resize(2);
    const Tensor empty = dense_depth(pts, 10, 10);
    EXPECT_TRUE(std::all_of(empty.data.begin(), empty.data.end(), [](float x) { return x == 0; }));
    pts.u[0] = 10;
    EXPECT_THROW(dense_depth(pts, 10, 10), Error);
}

// SciPy's LinearNDInterpolator(fill_value=0) against rasterize_triangulation.
// Integer pixel positions are very often co-circular (4+ points on one circle), so the Delaunay
// triangulation is not unique and the split of such cells depends on the algorithm and the input
// order (across a depth edge that changes values by metres; SciPy on its own points shuffled
// agrees with itself on only 98.4-99.1% of the pixels, and cv::Subdiv2D, used before, on
// 98.3-99.1%). delaunay_triangulate calls Qhull as SciPy does, on the same list, so:
// - pass 0 (SciPy on exactly our point list): same triangles, every pixel within float rounding
//   (measured max 7.6e-6 m on all three frames);
// - pass 1 (SciPy on NumPy's own float64 projection, end to end): 2, 0, 2 of ~20k points land on
//   a neighbouring pixel in float32 (Projection.KittiMatchesNumpyFloat64), which changes the
//   triangles around them: measured 99.9959%, 100%, 99.9982% within 1 cm (max 7.7 cm);
// - pass 2 (depth linear in (u, v)): every triangulation gives the same values, exact to 1e-4.
// The covered region (convex hull) must be identical in all passes.
TEST(DenseDepth, KittiMatchesScipy) {
    if (!offnet_test::python_has("numpy scipy cv2")) GTEST_SKIP() << "/usr/bin/python3 lacks numpy/scipy/cv2";
    for (const char* id : kKittiFrames) {
        const std::string velo = kitti("velodyne", id, ".bin"), calib = kitti("calib", id, ".txt"),
                          image = kitti("image_2", id, ".png");
        const ImageU8 img = read_rgb(image);
        const int W = img.width, H = img.height;
        const ProjectedPoints pts =
            project_points(read_lidar_bin(velo, 4), kitti_projection(read_kitti_calib(calib), W, H));
        const Triangulation tri = delaunay_triangulate(pts, W, H);
        const std::string common = "--velo " + velo + " --calib " + calib + " --image " + image;
        // pass 0: SciPy on our point list; 1: SciPy on NumPy's own projection (end to end);
        // 2: our positions with planar depth 10 + 0.01 u + 0.02 v (tie-free).
        for (int pass = 0; pass < 3; ++pass) {
            Triangulation t = tri;
            if (pass == 2)
                for (size_t i = 0; i < t.depth.size(); ++i) t.depth[i] = 10.0f + 0.01f * t.px[i] + 0.02f * t.py[i];
            const Tensor d = rasterize_triangulation(t, W, H);
            Tensor uvd({static_cast<int64_t>(t.px.size()), 3});
            for (size_t i = 0; i < t.px.size(); ++i) {
                uvd.data[3 * i] = t.px[i];
                uvd.data[3 * i + 1] = t.py[i];
                uvd.data[3 * i + 2] = t.depth[i];
            }
            const std::string pin = scratch(std::string("pts_") + id + ".npy");
            const std::string out = scratch(std::string("dense_") + id + ".npy");
            save_npy(pin, uvd);
            ASSERT_TRUE(offnet_test::run_script("make_depth_golden.py",
                                                common + (pass == 1 ? "" : " --points-in " + pin) + " --dense-out " + out));
            const Tensor ref = load_npy(out);
            ASSERT_EQ(ref.shape, d.shape);
            size_t covered = 0, within = 0, one_side = 0;
            double max_err = 0;
            for (size_t p = 0; p < d.data.size(); ++p) {
                if (d.data[p] == 0 && ref.data[p] == 0) continue;
                ++covered;
                const double e = std::fabs(d.data[p] - (double)ref.data[p]);
                if (e <= (pass == 2 ? 1e-4 : 0.01)) ++within;
                if ((d.data[p] == 0) != (ref.data[p] == 0)) ++one_side;
                max_err = std::max(max_err, e);
            }
            const double frac = double(within) / covered;
            static const char* what[] = {"our point list", "NumPy's own points", "planar depth"};
            std::printf("  KITTI %s dense vs SciPy (%s): %zu covered px, %.4f%% within %s, "
                        "%zu px covered by one side only, max |diff| %.3g m\n",
                        id, what[pass], covered, 100 * frac, pass == 2 ? "1e-4 m" : "1 cm", one_side, max_err);
            if (pass == 0) {
                EXPECT_EQ(within, covered) << id;
                EXPECT_LT(max_err, 1e-4) << id;
            } else if (pass == 1) {
                EXPECT_GE(frac, 0.9999) << id;
            } else {
                EXPECT_EQ(within, covered) << id;
            }
            EXPECT_LE(one_side, covered / 10000) << id;  // the hull: measured 0
        }
    }
}

// ================================================================== SNE normals

TEST(Sne, ExplicitBranchesEqualIeeeEvaluationBitForBit) {
    // Random depth with many holes and ties (quantized like a PNG), plus the image border.
    const Tensor z = offnet_test::depth_with_holes_and_ties();
    const CameraIntrinsics k{500.0f, 480.0f, 40.3f, 29.7f};
    for (bool shift : {true, false}) {
        const Tensor a = sne_normals_ref(z, k, shift), b = sne_ieee(z, k, shift);
        size_t diff = 0;
        for (size_t i = 0; i < a.data.size(); ++i) diff += !same_bits(a.data[i], b.data[i]);
        EXPECT_EQ(diff, 0u);
    }
    // And on a real frame.
    const std::string ts = kOrfdFrames[0];
    const Tensor depth = read_depth_png(data_path("orfd-examples/y0613_1242/dense_depth/" + ts + ".png"), 256.0f);
    const CameraIntrinsics ko = read_orfd_calib(data_path("orfd-examples/y0613_1242/calib/" + ts + ".txt")).intrinsics();
    const Tensor a = sne_normals_ref(depth, ko), b = sne_ieee(depth, ko, true);
    size_t diff = 0;
    for (size_t i = 0; i < a.data.size(); ++i) diff += !same_bits(a.data[i], b.data[i]);
    EXPECT_EQ(diff, 0u);
}

TEST(Sne, MatchesPytorchOnOrfdAndKittiRoad) {
    if (!offnet_test::python_has("numpy torch cv2")) GTEST_SKIP() << "/usr/bin/python3 lacks numpy/torch/cv2";
    struct Case { std::string name, depth, args; Tensor z; CameraIntrinsics k; bool shift; };
    std::vector<Case> cases;
    for (const char* ts : kOrfdFrames) {
        const std::string dir = data_path("orfd-examples/y0613_1242/");
        const std::string dpng = dir + "dense_depth/" + ts + ".png", cal = dir + "calib/" + ts + ".txt";
        cases.push_back({std::string("ORFD ") + ts, dpng, "--scale 256 --orfd-calib " + cal,
                         read_depth_png(dpng, 256.0f), read_orfd_calib(cal).intrinsics(), true});
    }
    {
        const std::string dpng = data_path("kitti-road-sne/depth_u16.png");
        const CameraIntrinsics k = read_kitti_calib(data_path("kitti-road-sne/calib.txt")).intrinsics();
        char buf[200];
        std::snprintf(buf, sizeof buf, "--scale 1000 --fx %.9g --fy %.9g --cx %.9g --cy %.9g --no-shift-cy", k.fx, k.fy, k.cx, k.cy);
        cases.push_back({"KITTI road", dpng, buf, read_depth_png(dpng, 1000.0f), k, false});
    }
    for (const Case& c : cases) {
        const std::string out = scratch("sne_golden.npy");
        ASSERT_TRUE(offnet_test::run_script("make_sne_golden.py", "--depth " + c.depth + " " + c.args + " --out " + out));
        const Tensor ref = load_npy(out);
        const Tensor got = sne_normals_ref(c.z, c.k, c.shift);
        ASSERT_EQ(ref.shape, got.shape) << c.name;
        const NormalsDiff d = compare_normals(got, ref, 1e-4f);
        const double frac = double(d.within) / d.pixels;
        std::printf("  SNE %s: %.5f%% of pixels within 1e-4, max |diff| %.3g, fallback mismatches %zu\n",
                    c.name.c_str(), 100 * frac, d.max_abs, d.fallback_mismatch);
        EXPECT_GE(frac, 0.999) << c.name;
        EXPECT_EQ(d.fallback_mismatch, 0u) << c.name;
    }
}

namespace {
// Ray-cast depth of a scene for a pinhole camera at the origin looking along +z (y down).
// Each surface: returns the ray parameter Z (depth) or +inf if missed.
struct Scene {
    int w = 320, h = 240;
    float f = 500, cx = 160.5f, cy = 120.5f;
};
}  // namespace

TEST(Sne, TiltedPlaneGivesOneNormal) {
    const Scene s;
    // Plane 0.5 X + 0.3 Y - Z = -10, normal (0.5, 0.3, -1) / |.|.
    Tensor z({s.h, s.w});
    for (int v = 0; v < s.h; ++v)
        for (int u = 0; u < s.w; ++u) {
            const double rx = (u - s.cx) / s.f, ry = (v - s.cy) / s.f;
            z.data[v * s.w + u] = static_cast<float>(-10.0 / (0.5 * rx + 0.3 * ry - 1.0));
        }
    const Tensor n = sne_normals_ref(z, {s.f, s.f, s.cx, s.cy}, false);
    const double len = std::sqrt(0.25 + 0.09 + 1.0);
    const double expect[3] = {-0.5 / len, -0.3 / len, 1.0 / len};  // sign rule: ny <= 0
    double max_err = 0;
    const size_t plane = static_cast<size_t>(s.w) * s.h;
    for (int v = 1; v + 1 < s.h; ++v)
        for (int u = 1; u + 1 < s.w; ++u)
            for (int c = 0; c < 3; ++c)
                max_err = std::max(max_err, std::fabs(n.data[c * plane + v * s.w + u] - expect[c]));
    std::printf("  tilted plane: max |n - n_true| over interior %.2e\n", max_err);
    EXPECT_LT(max_err, 1e-3);
}

TEST(Sne, BoxOnGroundGivesFaceNormals) {
    const Scene s;
    // Ground Y = 1.5 (camera 1.5 m up, y down), box X in [2, 4], Y in [0, 1.5], Z in [8, 12].
    Tensor z({s.h, s.w});
    std::vector<int> label(static_cast<size_t>(s.w) * s.h, 0);  // 0 sky, 1 ground, 2 front, 3 left side
    for (int v = 0; v < s.h; ++v)
        for (int u = 0; u < s.w; ++u) {
            const double rx = (u - s.cx) / s.f, ry = (v - s.cy) / s.f;
            double best = INFINITY;
            int lab = 0;
            if (ry > 0 && 1.5 / ry < 60) best = 1.5 / ry, lab = 1;
            const double t_front = 8.0;  // plane Z = 8
            if (rx * t_front >= 2 && rx * t_front <= 4 && ry * t_front >= 0 && ry * t_front <= 1.5 && t_front < best)
                best = t_front, lab = 2;
            if (rx > 0) {
                const double t_side = 2.0 / rx;  // plane X = 2
                if (t_side >= 8 && t_side <= 12 && ry * t_side >= 0 && ry * t_side <= 1.5 && t_side < best)
                    best = t_side, lab = 3;
            }
            z.data[v * s.w + u] = lab ? static_cast<float>(best) : 0.0f;
            label[v * s.w + u] = lab;
        }
    const Tensor n = sne_normals_ref(z, {s.f, s.f, s.cx, s.cy}, false);
    const size_t plane = static_cast<size_t>(s.w) * s.h;
    // Interior pixels: the 5x5 window around them has a single label.
    size_t counted[4] = {0, 0, 0, 0}, bad[4] = {0, 0, 0, 0};
    for (int v = 2; v + 2 < s.h; ++v)
        for (int u = 2; u + 2 < s.w; ++u) {
            const int lab = label[v * s.w + u];
            bool uniform = true;
            for (int dv = -2; dv <= 2 && uniform; ++dv)
                for (int du = -2; du <= 2; ++du) uniform &= label[(v + dv) * s.w + u + du] == lab;
            if (!uniform || lab == 0) continue;
            const float nx = n.data[v * s.w + u], ny = n.data[plane + v * s.w + u], nz = n.data[2 * plane + v * s.w + u];
            bool ok = false;
            if (lab == 1) ok = std::fabs(nx) < 1e-3 && std::fabs(ny + 1) < 1e-3 && std::fabs(nz) < 1e-3;
            if (lab == 2) ok = nx == 0 && ny == 0 && nz == -1;  // fronto-parallel: 0/0 -> fallback (0,0,-1)
            if (lab == 3) ok = std::fabs(std::fabs(nx) - 1) < 1e-3 && std::fabs(ny) < 1e-3 && std::fabs(nz) < 1e-3;
            ++counted[lab];
            bad[lab] += !ok;
        }
    std::printf("  box scene: ground %zu px (%zu off), front %zu px (%zu off), side %zu px (%zu off)\n",
                counted[1], bad[1], counted[2], bad[2], counted[3], bad[3]);
    for (int lab = 1; lab <= 3; ++lab) {
        EXPECT_GT(counted[lab], 100u) << lab;
        EXPECT_EQ(bad[lab], 0u) << lab;
    }
}

TEST(Sne, RejectsBadInput) {
    EXPECT_THROW(sne_normals_ref(Tensor({2, 3, 4}), {1, 1, 0, 0}), Error);
    EXPECT_THROW(sne_normals_ref(Tensor({3, 4}, -1.0f), {1, 1, 0, 0}), Error);
    EXPECT_THROW(sne_normals_ref(Tensor({3, 4}, NAN), {1, 1, 0, 0}), Error);
    EXPECT_THROW(sne_normals_ref(Tensor({3, 4}, 1.0f), {0, 1, 0, 0}), Error);
    // All-zero depth: every pixel is the fallback.
    const Tensor n = sne_normals_ref(Tensor({3, 4}, 0.0f), {1, 1, 0, 0});
    for (int p = 0; p < 12; ++p) EXPECT_EQ(n.data[24 + p], -1.0f);
}

// ================================================================== network inputs

TEST(PrepareInputs, MatchesOpenCvPython) {
    if (!offnet_test::python_has("numpy cv2")) GTEST_SKIP() << "/usr/bin/python3 lacks numpy/cv2";
    const std::string ts = kOrfdFrames[0];
    const std::string dir = data_path("orfd-examples/y0613_1242/");
    const std::string rgb_png = dir + "image_data/" + ts + ".png";
    const Tensor normals = sne_normals_ref(read_depth_png(dir + "dense_depth/" + ts + ".png", 256.0f),
                                           read_orfd_calib(dir + "calib/" + ts + ".txt").intrinsics());
    const std::string nin = scratch("normals_in.npy"), rout = scratch("rgb_golden.npy"), nout = scratch("normals_golden.npy");
    save_npy(nin, normals);
    ASSERT_TRUE(offnet_test::run_script("make_resize_golden.py", "--rgb " + rgb_png + " --normals " + nin +
                                                                     " --width 1280 --height 704 --rgb-out " + rout +
                                                                     " --normals-out " + nout));
    const Tensor rgb = prepare_rgb(read_rgb(rgb_png), 1280, 704);
    const Tensor rgb_ref = load_npy(rout);
    ASSERT_EQ(rgb.shape, (std::vector<int64_t>{1, 3, 704, 1280}));
    ASSERT_EQ(rgb_ref.shape, rgb.shape);
    EXPECT_EQ(rgb.data, rgb_ref.data);  // same OpenCV underneath: bit-exact
    const Tensor rn = resize_normals(normals, 1280, 704);
    const Tensor rn_ref = load_npy(nout);
    ASSERT_EQ(rn_ref.shape, rn.shape);
    double max_diff = 0;
    for (size_t i = 0; i < rn.data.size(); ++i) max_diff = std::max(max_diff, (double)std::fabs(rn.data[i] - rn_ref.data[i]));
    std::printf("  resize vs OpenCV-Python: rgb bit-exact, normals max |diff| %.3g\n", max_diff);
    EXPECT_EQ(max_diff, 0.0);
}

TEST(PrepareInputs, SizesAndPicture) {
    ImageU8 img{64, 32, 3, std::vector<uint8_t>(64 * 32 * 3, 255)};
    const Tensor t = prepare_rgb(img, 32, 32);
    EXPECT_EQ(t.shape, (std::vector<int64_t>{1, 3, 32, 32}));
    EXPECT_EQ(t.data[0], 1.0f);
    EXPECT_THROW(prepare_rgb(img, 30, 32), Error);
    img.data.pop_back();
    EXPECT_THROW(prepare_rgb(img, 32, 32), Error);
    EXPECT_THROW(resize_normals(Tensor({2, 4, 4}), 32, 32), Error);
    Tensor n({3, 1, 2}, {0.0f, 1.0f, 0.0f, -1.0f, -1.0f, 0.5f});
    const ImageU8 pic = normals_to_rgb_image(n);
    // (0,0,-1) -> (128, 128, 0) with 127.5 rounding half to even; (1,-1,0.5) -> (255, 0, 191).
    EXPECT_EQ(pic.data, (std::vector<uint8_t>{128, 128, 0, 255, 0, 191}));
    write_rgb_png(scratch("pic.png"), pic);
    EXPECT_EQ(read_rgb(scratch("pic.png")).data, pic.data);
}
