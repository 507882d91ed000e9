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

#include "support/golden_skip.hpp"

#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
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

std::string kitti(const std::string& dir, const std::string& id, const std::string& ext) {
    return data_path("kitti-object/training/" + dir + "/" + id + ext);
}

// ------------------------------------------------------------------ naive IEEE SNE
// The published formula evaluated directly with IEEE propagation (no special cases), to check
// that the explicit branches of sne_normals_ref reproduce it bit for bit. Conv2d: Gu, Gv and the
// neighbour differences as 3x3 cross-correlations (zero padding) that multiply all nine taps, as
// F.conv2d does; TwoTap: the two non-zero taps and plain differences. mask_nonpositive_y: the
// published `Z[Y <= 0] = 0; Y[Y <= 0] = 0` after X, Y were computed from the depth.
Tensor sne_ieee(const Tensor& Zt, CameraIntrinsics k, bool shift, SneOptions o = {}) {
    const int h = static_cast<int>(Zt.dim(0)), w = static_cast<int>(Zt.dim(1));
    const float cy = shift ? k.cy - 8.0f : k.cy;
    std::vector<float> Zm(Zt.data), Xa(Zt.data.size()), Ya(Zt.data.size());
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            const int i = v * w + u;
            Xa[i] = (Zt.data[i] * (u - k.cx)) / k.fx;
            Ya[i] = (Zt.data[i] * (v - cy)) / k.fx;
            if (o.mask_nonpositive_y && Ya[i] <= 0) Zm[i] = 0, Ya[i] = 0;
        }
    auto out_of = [&](int v, int u) { return v < 0 || v >= h || u < 0 || u >= w; };
    auto Z = [&](int v, int u) { return out_of(v, u) ? 0.0f : Zm[v * w + u]; };
    auto X = [&](int v, int u) { return out_of(v, u) ? 0.0f : Xa[v * w + u]; };
    auto Y = [&](int v, int u) { return out_of(v, u) ? 0.0f : Ya[v * w + u]; };
    auto D = [&](int v, int u) { return out_of(v, u) ? 0.0f : 1.0f / Zm[v * w + u]; };
    auto conv = [](auto f, const float* kern, int v, int u) {
        float s = 0.0f;
        for (int t = 0; t < 9; ++t) s += kern[t] * f(v + t / 3 - 1, u + t % 3 - 1);
        return s;
    };
    static const float kGu[9] = {0, 0, 0, -1, 0, 1, 0, 0, 0}, kGv[9] = {0, -1, 0, 0, 0, 0, 0, 1, 0};
    const bool c2 = o.gradient == SneGradient::Conv2d;
    auto nan0 = [](float x) { return std::isnan(x) ? 0.0f : x; };
    Tensor out({3, h, w});
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            const float Gu = c2 ? conv(D, kGu, v, u) : D(v, u + 1) - D(v, u - 1);
            const float Gv = c2 ? conv(D, kGv, v, u) : D(v + 1, u) - D(v - 1, u);
            const float nx_t = Gu * k.fx;
            const float ny_t = Gv * k.fy;
            const float phi = std::atan(ny_t / nx_t) + 3.141592657f;
            const float a = std::cos(phi), b = std::sin(phi);
            float sx = 0, sy = 0, sz = 0;
            for (int dv = -1; dv <= 1; ++dv)
                for (int du = -1; du <= 1; ++du) {
                    if (!dv && !du) continue;
                    float kd[9] = {0, 0, 0, 0, 1, 0, 0, 0, 0};  // published diffKernelArray row
                    kd[(dv + 1) * 3 + du + 1] = -1;
                    const float Xd = c2 ? conv(X, kd, v, u) : X(v, u) - X(v + dv, u + du);
                    const float Yd = c2 ? conv(Y, kd, v, u) : Y(v, u) - Y(v + dv, u + du);
                    const float Zd = c2 ? conv(Z, kd, v, u) : Z(v, u) - Z(v + dv, u + du);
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

// The four option combinations, default first.
const SneOptions kSneModes[] = {{SneGradient::Conv2d, false},
                                {SneGradient::TwoTap, false},
                                {SneGradient::Conv2d, true},
                                {SneGradient::TwoTap, true}};
std::string mode_name(SneOptions o) {
    return std::string(o.gradient == SneGradient::Conv2d ? "conv2d" : "two-tap") +
           (o.mask_nonpositive_y ? "+mask-y" : "");
}
// make_sne_golden.py flags for a mode.
std::string mode_flags(SneOptions o) {
    return std::string(o.gradient == SneGradient::TwoTap ? " --two-tap" : "") +
           (o.mask_nonpositive_y ? " --mask-y" : "");
}

bool is_fallback(const Tensor& n, size_t p) {
    const size_t plane = n.data.size() / 3;
    return n.data[p] == 0.0f && n.data[plane + p] == 0.0f && n.data[2 * plane + p] == -1.0f;
}

bool same_bits(float a, float b) { return std::memcmp(&a, &b, 4) == 0; }

// ------------------------------------------------------------------ SNE comparison summary

}  // namespace

// ================================================================== projection

TEST(Projection, KittiMatchesNumpyFloat64) {
    if (!offnet_test::python_has("numpy scipy cv2")) OFFNET_GOLDEN_SKIP() << "/usr/bin/python3 lacks numpy/scipy/cv2";
    for (const char* id : kKittiFrames) {
        const std::string velo = kitti("velodyne", id, ".bin"), calib = kitti("calib", id, ".txt"),
                          image = kitti("image_2", id, ".png");
        const std::string golden = scratch(std::string("proj_") + id + ".npy");
        ASSERT_TRUE(offnet_test::run_script("make_depth_golden.py", "--velo " + velo + " --calib " + calib +
                                                                        " --image " + image + " --points-out " +
                                                                        golden));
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
            if (it == ref_at.end()) {
                ++only_cpp;
                continue;
            }
            const float* r = &ref.data[4 * it->second];
            if (pts.u[i] != static_cast<int>(r[1]) || pts.v[i] != static_cast<int>(r[2]))
                ++moved;
            else
                ++same;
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
        if (keep != (it != cpp_at.end())) {
            ++differ;
            continue;
        }
        if (keep && (pts.u[it->second] != u || pts.v[it->second] != v)) ++differ;
    }
    std::printf("  ORFD synthetic: %zu of 200000 kept (float64 %zu), %zu differ in keep/pixel\n", pts.size(), ref_kept,
                differ);
    EXPECT_GT(ref_kept, 10000u);
    EXPECT_LE(differ, ref_kept / 1000 + 1);
}

TEST(Projection, FiltersAndSparseMinimum) {
    // Identity-like camera: M = K [I | 0] with fx = fy = 10, cx = cy = 5.
    ProjectionParams p{{10, 0, 5, 0, 0, 10, 5, 0, 0, 0, 1, 0}, {1, 0, 0, 0}, 8, 6};
    PointCloud pc;
    pc.xyz = {0.1f,  0.0f, 1.0f,   // su/s = 6 -> u = 5, v = 4 (5 - 1)
              0.1f,  0.0f, 2.0f,   // u = round(5.5) - 1 = 5 (half to even: 6 - 1)
              0.1f,  0.0f, -1.0f,  // s < 0: dropped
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
    if (!offnet_test::python_has("numpy scipy cv2")) OFFNET_GOLDEN_SKIP() << "/usr/bin/python3 lacks numpy/scipy/cv2";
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
            ASSERT_TRUE(
                offnet_test::run_script("make_depth_golden.py",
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
    // Random depth with many holes and ties (quantized like a PNG), plus the image border; cy in
    // the middle of the image so that mask-y masks the upper half (and Z = 0 pixels below).
    const Tensor z = offnet_test::depth_with_holes_and_ties();
    const CameraIntrinsics k{500.0f, 480.0f, 40.3f, 29.7f};
    for (const SneOptions& o : kSneModes)
        for (bool shift : {true, false}) {
            const Tensor a = sne_normals_ref(z, k, shift, o), b = sne_ieee(z, k, shift, o);
            size_t diff = 0;
            for (size_t i = 0; i < a.data.size(); ++i) diff += !same_bits(a.data[i], b.data[i]);
            EXPECT_EQ(diff, 0u) << mode_name(o) << " shift " << shift;
        }
    // And on a real ORFD frame and the KITTI road frame.
    const std::string ts = kOrfdFrames[0];
    const Tensor depth = read_depth_png(data_path("orfd-examples/y0613_1242/dense_depth/" + ts + ".png"), 256.0f);
    const CameraIntrinsics ko =
        read_orfd_calib(data_path("orfd-examples/y0613_1242/calib/" + ts + ".txt")).intrinsics();
    const Tensor dk = read_depth_png(data_path("kitti-road-sne/depth_u16.png"), 1000.0f);
    const CameraIntrinsics kk = read_kitti_calib(data_path("kitti-road-sne/calib.txt")).intrinsics();
    for (const SneOptions& o : kSneModes) {
        const Tensor& zz = o.mask_nonpositive_y ? dk : depth;
        const CameraIntrinsics kz = o.mask_nonpositive_y ? kk : ko;
        const bool shift = !o.mask_nonpositive_y;
        const Tensor a = sne_normals_ref(zz, kz, shift, o), b = sne_ieee(zz, kz, shift, o);
        size_t diff = 0;
        for (size_t i = 0; i < a.data.size(); ++i) diff += !same_bits(a.data[i], b.data[i]);
        EXPECT_EQ(diff, 0u) << mode_name(o);
    }
}

// The published PyTorch code (scripts/golden/make_sne_golden.py) against the reference. Required: every
// pixel within 1e-4 (max over channels; the only difference left is libm's vs PyTorch's float32
// atan/sin/cos, a few ulps, amplified where sz is small) and the identical fallback pixel set.
TEST(Sne, MatchesPytorchOnOrfdAndKittiRoad) {
    if (!offnet_test::python_has("numpy torch cv2")) OFFNET_GOLDEN_SKIP() << "/usr/bin/python3 lacks numpy/torch/cv2";
    struct Case {
        std::string name, depth, args;
        Tensor z;
        CameraIntrinsics k;
        bool shift;
        SneOptions o;
    };
    std::vector<Case> cases;
    for (const char* ts : kOrfdFrames) {
        const std::string dir = data_path("orfd-examples/y0613_1242/");
        const std::string dpng = dir + "dense_depth/" + ts + ".png", cal = dir + "calib/" + ts + ".txt";
        cases.push_back({std::string("ORFD ") + ts,
                         dpng,
                         "--scale 256 --orfd-calib " + cal,
                         read_depth_png(dpng, 256.0f),
                         read_orfd_calib(cal).intrinsics(),
                         true,
                         {}});
    }
    // The earlier two-tap reading stays available and matches its own golden.
    cases.push_back(cases.back());
    cases.back().name += " two-tap";
    cases.back().args += " --two-tap";
    cases.back().o.gradient = SneGradient::TwoTap;
    {
        const std::string dpng = data_path("kitti-road-sne/depth_u16.png");
        const CameraIntrinsics k = read_kitti_calib(data_path("kitti-road-sne/calib.txt")).intrinsics();
        char buf[200];
        std::snprintf(buf, sizeof buf, "--scale 1000 --fx %.9g --fy %.9g --cx %.9g --cy %.9g --no-shift-cy", k.fx, k.fy,
                      k.cx, k.cy);
        const Tensor z = read_depth_png(dpng, 1000.0f);
        for (const SneOptions& o : kSneModes)
            cases.push_back({"KITTI road " + mode_name(o), dpng, buf + mode_flags(o), z, k, false, o});
    }
    for (const Case& c : cases) {
        const std::string out = scratch("sne_golden.npy");
        ASSERT_TRUE(
            offnet_test::run_script("make_sne_golden.py", "--depth " + c.depth + " " + c.args + " --out " + out));
        const Tensor ref = load_npy(out);
        const Tensor got = sne_normals_ref(c.z, c.k, c.shift, c.o);
        ASSERT_EQ(ref.shape, got.shape) << c.name;
        const NormalsDiff d = compare_normals(got, ref, 1e-4f);
        size_t fallbacks = 0;
        for (size_t p = 0; p < d.pixels; ++p) fallbacks += is_fallback(got, p);
        std::printf("  SNE %s: %.5f%% of pixels within 1e-4, max |diff| %.3g, %zu fallback px, "
                    "fallback mismatches %zu\n",
                    c.name.c_str(), 100.0 * d.within / d.pixels, d.max_abs, fallbacks, d.fallback_mismatch);
        EXPECT_EQ(d.within, d.pixels) << c.name;
        EXPECT_EQ(d.fallback_mismatch, 0u) << c.name;
    }
}

// On bundled frame 1623721492790 the published conv2d and the two-tap reading differ: exactly on
// the pixels that have a zero-depth pixel in their 3x3 window (spec section 3: 140 pixels) but
// not among their 4-neighbours, all of them fallbacks in the conv2d form; elsewhere bit-equal.
TEST(Sne, Conv2dDiffersFromTwoTapOnlyByFallbacksOnOrfdFrame) {
    const std::string ts = "1623721492790";
    const Tensor z = read_depth_png(data_path("orfd-examples/y0613_1242/dense_depth/" + ts + ".png"), 256.0f);
    const CameraIntrinsics k = read_orfd_calib(data_path("orfd-examples/y0613_1242/calib/" + ts + ".txt")).intrinsics();
    const Tensor conv = sne_normals_ref(z, k), two = sne_normals_ref(z, k, true, {SneGradient::TwoTap, false});
    const int h = static_cast<int>(z.dim(0)), w = static_cast<int>(z.dim(1));
    const size_t plane = static_cast<size_t>(h) * w;
    size_t differ = 0, differ_not_fallback = 0, window_zero = 0, predicted_mismatch = 0;
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            const size_t p = static_cast<size_t>(v) * w + u;
            bool zero_in_window = false;
            for (int dv = -1; dv <= 1; ++dv)
                for (int du = -1; du <= 1; ++du) {
                    const int qv = v + dv, qu = u + du;
                    if (qv >= 0 && qv < h && qu >= 0 && qu < w && z.data[qv * w + qu] == 0) zero_in_window = true;
                }
            window_zero += zero_in_window;
            bool d = false;
            for (int c = 0; c < 3; ++c) d |= !same_bits(conv.data[c * plane + p], two.data[c * plane + p]);
            differ += d;
            if (d && !is_fallback(conv, p)) ++differ_not_fallback;
            // conv2d fallback set = two-tap's plus every pixel with a zero-depth pixel in its window
            if (is_fallback(conv, p) != (is_fallback(two, p) || zero_in_window)) ++predicted_mismatch;
        }
    std::printf("  ORFD %s: conv2d and two-tap differ on %zu px (%.4f%%), %zu px have a zero in their 3x3 window\n",
                ts.c_str(), differ, 100.0 * differ / plane, window_zero);
    EXPECT_GT(differ, 0u);
    EXPECT_EQ(differ, 140u);  // spec section 3, measured against the published code
    EXPECT_EQ(differ_not_fallback, 0u);
    EXPECT_EQ(predicted_mismatch, 0u);
}

TEST(Sne, Conv2dWindowCentreAndBorderSemantics) {
    // 7x9 plane-like depth (no zero): conv2d == two-tap bit for bit, borders included (outside
    // the image D = 0 is finite padding, not a hole).
    Tensor z({7, 9});
    for (int v = 0; v < 7; ++v)
        for (int u = 0; u < 9; ++u) z.data[v * 9 + u] = 4.0f + 0.25f * u + 0.5f * v + 0.0625f * ((u * v) % 3);
    const CameraIntrinsics k{300.0f, 310.0f, 4.2f, 3.1f};
    const SneOptions two{SneGradient::TwoTap, false};
    EXPECT_EQ(sne_normals_ref(z, k, false).data, sne_normals_ref(z, k, false, two).data);
    for (int p = 0; p < 63; ++p) EXPECT_FALSE(is_fallback(sne_normals_ref(z, k, false), p)) << p;
    // One hole at the centre pixel (3, 4): conv2d makes the hole itself (0 * D(p) = 0 * inf = NaN)
    // and its 8 neighbours fallbacks and nothing else; two-tap only its 4-neighbours (the hole's
    // own gradient does not read D(p); its normal comes from the neighbours).
    z.data[3 * 9 + 4] = 0;
    const Tensor c = sne_normals_ref(z, k, false), t = sne_normals_ref(z, k, false, two);
    for (int v = 0; v < 7; ++v)
        for (int u = 0; u < 9; ++u) {
            const int p = v * 9 + u, dv = std::abs(v - 3), du = std::abs(u - 4);
            EXPECT_EQ(is_fallback(c, p), dv <= 1 && du <= 1) << v << "," << u;
            EXPECT_EQ(is_fallback(t, p), dv + du == 1) << v << "," << u;
        }
    EXPECT_EQ(c.data, sne_ieee(z, k, false).data);
    EXPECT_EQ(t.data, sne_ieee(z, k, false, two).data);
}

TEST(Sne, MaskNonpositiveYOnKittiRoad) {
    // SNE-RoadSeg's original: Z = 0 where Y <= 0 (v <= cy or no depth), so with conv2d a pixel is
    // a fallback exactly when its 3x3 window holds such a pixel or the two-tap reading gives it.
    const Tensor z = read_depth_png(data_path("kitti-road-sne/depth_u16.png"), 1000.0f);
    const CameraIntrinsics k = read_kitti_calib(data_path("kitti-road-sne/calib.txt")).intrinsics();
    const Tensor plain = sne_normals_ref(z, k, false);
    const Tensor masked = sne_normals_ref(z, k, false, {SneGradient::Conv2d, true});
    const int h = static_cast<int>(z.dim(0)), w = static_cast<int>(z.dim(1));
    const size_t plane = static_cast<size_t>(h) * w;
    auto y_nonpos = [&](int v, int u) { return (z.data[v * w + u] * (v - k.cy)) / k.fx <= 0.0f; };
    size_t newly_fallback = 0, other_changed = 0, mismatch = 0;
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            const size_t p = static_cast<size_t>(v) * w + u;
            bool any = false;
            for (int qv = std::max(v - 1, 0); qv <= std::min(v + 1, h - 1); ++qv)
                for (int qu = std::max(u - 1, 0); qu <= std::min(u + 1, w - 1); ++qu) any |= y_nonpos(qv, qu);
            mismatch += is_fallback(masked, p) != (any || is_fallback(plain, p));
            if (is_fallback(masked, p) && !is_fallback(plain, p)) ++newly_fallback;
            bool changed = false;
            for (int c = 0; c < 3; ++c) changed |= !same_bits(masked.data[c * plane + p], plain.data[c * plane + p]);
            if (changed && !any) ++other_changed;
        }
    std::printf("  KITTI road: mask-y makes %zu more px fallbacks (%.2f%%)\n", newly_fallback,
                100.0 * newly_fallback / plane);
    EXPECT_GT(newly_fallback, 100u);  // LiDAR depth rows at or just above cy = 172.85 (higher up: no depth anyway)
    EXPECT_EQ(mismatch, 0u);
    EXPECT_EQ(other_changed, 0u);  // with conv2d, Y's zeroing only reaches pixels that fall back anyway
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
            const float nx = n.data[v * s.w + u], ny = n.data[plane + v * s.w + u],
                        nz = n.data[2 * plane + v * s.w + u];
            bool ok = false;
            if (lab == 1) ok = std::fabs(nx) < 1e-3 && std::fabs(ny + 1) < 1e-3 && std::fabs(nz) < 1e-3;
            if (lab == 2) ok = nx == 0 && ny == 0 && nz == -1;  // fronto-parallel: 0/0 -> fallback (0,0,-1)
            if (lab == 3) ok = std::fabs(std::fabs(nx) - 1) < 1e-3 && std::fabs(ny) < 1e-3 && std::fabs(nz) < 1e-3;
            ++counted[lab];
            bad[lab] += !ok;
        }
    std::printf("  box scene: ground %zu px (%zu off), front %zu px (%zu off), side %zu px (%zu off)\n", counted[1],
                bad[1], counted[2], bad[2], counted[3], bad[3]);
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
    if (!offnet_test::python_has("numpy cv2")) OFFNET_GOLDEN_SKIP() << "/usr/bin/python3 lacks numpy/cv2";
    const std::string ts = kOrfdFrames[0];
    const std::string dir = data_path("orfd-examples/y0613_1242/");
    const std::string rgb_png = dir + "image_data/" + ts + ".png";
    const Tensor normals = sne_normals_ref(read_depth_png(dir + "dense_depth/" + ts + ".png", 256.0f),
                                           read_orfd_calib(dir + "calib/" + ts + ".txt").intrinsics());
    const std::string nin = scratch("normals_in.npy"), rout = scratch("rgb_golden.npy"),
                      nout = scratch("normals_golden.npy");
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
    for (size_t i = 0; i < rn.data.size(); ++i)
        max_diff = std::max(max_diff, (double)std::fabs(rn.data[i] - rn_ref.data[i]));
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
