// Dense depth from projected LiDAR points (spec section 4): Delaunay triangulation of the integer
// pixel positions, then barycentric interpolation at every pixel, 0 outside the convex hull.
//
// Triangulation uses OpenCV's cv::Subdiv2D: OpenCV is already a dependency (and packaged in
// Debian), so no extra library and no hand-written Delaunay. The triangulation runs on the CPU
// only; the GPU mirrors rasterize_triangulation, which is the exact per-pixel rule.
#include <algorithm>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet {
namespace {

// Subdiv2D surrounds the points by a virtual triangle whose corners sit about 3x the bounding
// rectangle away; hull triangles whose circumcircle contains such a corner are then missing,
// which leaves thin gaps along the convex hull (SciPy/Qhull fills them). With the bare image
// rectangle this lost 1.6-5.8% of the covered pixels on the KITTI frames; a rectangle padded by
// 8x the image size lost none (tests/test_sensor_ref.cpp). The in-circle test (OpenCV computes
// it in double on absolute coordinates) is exact for the real points at that size. Coverage is
// verified: the triangles' area must equal the convex hull's, else a larger pad is tried and
// finally an Error is thrown (never a silently incomplete hull).
constexpr int kHullPads[] = {8, 64, 512};

int64_t edge_fn(int ax, int ay, int bx, int by, int px, int py) {
    return static_cast<int64_t>(bx - ax) * (py - ay) - static_cast<int64_t>(by - ay) * (px - ax);
}

void triangulate_padded(Triangulation& tri, const std::vector<int>& index, int width, int height,
                        int pad_factor);

}  // namespace

Triangulation delaunay_triangulate(const ProjectedPoints& pts, int width, int height) {
    require(width > 0 && height > 0 && static_cast<int64_t>(width) * height <= (1 << 26),
            "delaunay_triangulate: image size must be positive and at most 2^26 pixels, got " +
                std::to_string(width) + "x" + std::to_string(height));
    require(pts.u.size() == pts.size() && pts.v.size() == pts.size(),
            "delaunay_triangulate: ProjectedPoints u/v/depth sizes differ");

    // Distinct pixels, smallest depth wins (same rule as sparse_depth). SciPy keeps whichever
    // duplicate Qhull happens to take (order dependent, no documented rule), so a coincident
    // pair with different depths is one source of disagreement with it.
    std::vector<int> index(static_cast<size_t>(width) * height, -1);
    Triangulation tri;
    for (size_t i = 0; i < pts.size(); ++i) {
        const int u = pts.u[i], v = pts.v[i];
        require(u >= 0 && u < width && v >= 0 && v < height,
                "delaunay_triangulate: point " + std::to_string(i) + " lies outside the image");
        const size_t key = static_cast<size_t>(v) * width + u;
        if (index[key] < 0) {
            index[key] = 0;  // mark; real index assigned below in raster order
        }
    }
    // Raster order for the unique points: deterministic and spatially coherent, which keeps
    // Subdiv2D's point location walks short.
    for (size_t key = 0; key < index.size(); ++key) {
        if (index[key] < 0) continue;
        index[key] = static_cast<int>(tri.px.size());
        tri.px.push_back(static_cast<float>(key % width));
        tri.py.push_back(static_cast<float>(key / width));
        tri.depth.push_back(0.0f);
    }
    std::vector<bool> set(tri.px.size(), false);
    for (size_t i = 0; i < pts.size(); ++i) {
        const int id = index[static_cast<size_t>(pts.v[i]) * width + pts.u[i]];
        if (!set[id] || pts.depth[i] < tri.depth[id]) tri.depth[id] = pts.depth[i];
        set[id] = true;
    }
    if (tri.px.size() < 3) return tri;

    // Twice the convex hull's area, exact (integer vertices).
    std::vector<cv::Point> pix(tri.px.size()), hull;
    for (size_t i = 0; i < pix.size(); ++i) pix[i] = cv::Point(static_cast<int>(tri.px[i]), static_cast<int>(tri.py[i]));
    cv::convexHull(pix, hull);
    int64_t hull_area2 = 0;
    for (size_t i = 0; i < hull.size(); ++i) {
        const cv::Point& a = hull[i];
        const cv::Point& b = hull[(i + 1) % hull.size()];
        hull_area2 += static_cast<int64_t>(a.x) * b.y - static_cast<int64_t>(b.x) * a.y;
    }
    hull_area2 = hull_area2 < 0 ? -hull_area2 : hull_area2;

    for (int pad_factor : kHullPads) {
        tri.triangles.clear();
        triangulate_padded(tri, index, width, height, pad_factor);
        int64_t area2 = 0;
        for (const auto& t : tri.triangles)
            area2 += edge_fn(static_cast<int>(tri.px[t[0]]), static_cast<int>(tri.py[t[0]]),
                             static_cast<int>(tri.px[t[1]]), static_cast<int>(tri.py[t[1]]),
                             static_cast<int>(tri.px[t[2]]), static_cast<int>(tri.py[t[2]]));
        if (area2 == hull_area2) return tri;
    }
    throw Error("delaunay_triangulate: cv::Subdiv2D's triangles do not cover the convex hull of the " +
                std::to_string(tri.px.size()) + " points (degenerate input?)");
}

namespace {

// Runs Subdiv2D on tri's unique points and fills tri.triangles (canonical order, see header).
void triangulate_padded(Triangulation& tri, const std::vector<int>& index, int width, int height,
                        int pad_factor) {
    std::vector<cv::Vec6f> list;
    try {
        const int pad = pad_factor * std::max(width, height);
        cv::Subdiv2D subdiv(cv::Rect(-pad, -pad, width + 2 * pad, height + 2 * pad));
        for (size_t i = 0; i < tri.px.size(); ++i) subdiv.insert(cv::Point2f(tri.px[i], tri.py[i]));
        subdiv.getTriangleList(list);
    } catch (const cv::Exception& e) {
        throw Error(std::string("delaunay_triangulate: cv::Subdiv2D failed: ") + e.what());
    }

    for (const cv::Vec6f& t : list) {
        std::array<int, 3> ids{};
        bool inner = true;
        for (int k = 0; k < 3 && inner; ++k) {
            const float x = t[2 * k], y = t[2 * k + 1];
            // Triangles touching the virtual outer corners lie outside the hull: drop them.
            if (!(x >= 0 && x < width && y >= 0 && y < height) || x != static_cast<int>(x) ||
                y != static_cast<int>(y)) {
                inner = false;
                break;
            }
            ids[k] = index[static_cast<size_t>(y) * width + static_cast<int>(x)];
            if (ids[k] < 0) inner = false;
        }
        if (!inner) continue;
        const int64_t area2 = edge_fn(static_cast<int>(tri.px[ids[0]]), static_cast<int>(tri.py[ids[0]]),
                                      static_cast<int>(tri.px[ids[1]]), static_cast<int>(tri.py[ids[1]]),
                                      static_cast<int>(tri.px[ids[2]]), static_cast<int>(tri.py[ids[2]]));
        if (area2 == 0) continue;  // degenerate (collinear) triangle covers no area
        if (area2 < 0) std::swap(ids[1], ids[2]);  // counter-clockwise in (x = u, y = v)
        // Rotate so the smallest index comes first (orientation preserved), for a canonical order.
        while (ids[0] > ids[1] || ids[0] > ids[2]) ids = {ids[1], ids[2], ids[0]};
        tri.triangles.push_back(ids);
    }
    std::sort(tri.triangles.begin(), tri.triangles.end());
    tri.triangles.erase(std::unique(tri.triangles.begin(), tri.triangles.end()), tri.triangles.end());
}

}  // namespace

Tensor rasterize_triangulation(const Triangulation& tri, int width, int height) {
    require(width > 0 && height > 0 && static_cast<int64_t>(width) * height <= (1 << 26),
            "rasterize_triangulation: image size must be positive and at most 2^26 pixels");
    require(tri.py.size() == tri.px.size() && tri.depth.size() == tri.px.size(),
            "rasterize_triangulation: px/py/depth sizes differ");
    Tensor out({height, width});
    std::vector<bool> owned(static_cast<size_t>(width) * height, false);
    const int n = static_cast<int>(tri.px.size());
    // Triangles in index order, first one to cover a pixel owns it (= smallest triangle index).
    for (const auto& t : tri.triangles) {
        require(t[0] >= 0 && t[0] < n && t[1] >= 0 && t[1] < n && t[2] >= 0 && t[2] < n,
                "rasterize_triangulation: triangle vertex index out of range");
        const int ax = static_cast<int>(tri.px[t[0]]), ay = static_cast<int>(tri.py[t[0]]);
        const int bx = static_cast<int>(tri.px[t[1]]), by = static_cast<int>(tri.py[t[1]]);
        const int cx = static_cast<int>(tri.px[t[2]]), cy = static_cast<int>(tri.py[t[2]]);
        const int64_t area = edge_fn(ax, ay, bx, by, cx, cy);
        if (area <= 0) continue;  // not counter-clockwise or degenerate: covers nothing
        const float da = tri.depth[t[0]], db = tri.depth[t[1]], dc = tri.depth[t[2]];
        const int x0 = std::max(0, std::min({ax, bx, cx})), x1 = std::min(width - 1, std::max({ax, bx, cx}));
        const int y0 = std::max(0, std::min({ay, by, cy})), y1 = std::min(height - 1, std::max({ay, by, cy}));
        const float farea = static_cast<float>(area);
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const size_t pix = static_cast<size_t>(y) * width + x;
                if (owned[pix]) continue;
                // Edge functions: e0 is opposite vertex a, etc.; all >= 0 means inside or on edge.
                const int64_t e0 = edge_fn(bx, by, cx, cy, x, y);
                const int64_t e1 = edge_fn(cx, cy, ax, ay, x, y);
                const int64_t e2 = edge_fn(ax, ay, bx, by, x, y);
                if (e0 < 0 || e1 < 0 || e2 < 0) continue;
                owned[pix] = true;
                out.data[pix] = ((static_cast<float>(e0) * da + static_cast<float>(e1) * db) +
                                 static_cast<float>(e2) * dc) / farea;
            }
    }
    return out;
}

Tensor dense_depth(const ProjectedPoints& points, int width, int height) {
    return rasterize_triangulation(delaunay_triangulate(points, width, height), width, height);
}

}  // namespace offnet
