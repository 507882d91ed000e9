// Dense depth from projected LiDAR points (spec section 4): Delaunay triangulation of the integer
// pixel positions, then barycentric interpolation at every pixel, 0 outside the convex hull.
//
// Triangulation uses Qhull (libqhull_r, Debian's libqhull-dev), the library behind SciPy's
// scipy.spatial.Delaunay and so behind the LinearNDInterpolator the spec names. Integer pixel
// positions are very often co-circular, so the Delaunay triangulation is not unique; which of the
// valid ones comes out depends on the algorithm and on the input order. Calling Qhull with SciPy's
// options on the points in SciPy's order (the projection's scan order, duplicates kept, as
// (v, u)) makes the ties break the same way (cv::Subdiv2D, used before, agreed on only
// 98.3-99.1% of the pixels). The triangulation runs on the CPU only; the GPU mirrors
// rasterize_triangulation, which is the exact per-pixel rule.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet {
namespace {

// scipy.spatial.Delaunay's defaults for 2-D input (scipy/spatial/_qhull.pyx): qhull_options
// "Qbb Qc Qz Q12" plus the required "Qt" (triangulated output), mode "d" (Delaunay).
// Qc keeps coincident points out of the triangulation as "coplanar" points, so of several
// points on one pixel the one Qhull takes as a vertex (the first in input order, as far as
// seen) gives the pixel's depth, as in SciPy.
constexpr char kQhullCommand[] = "qhull d Qbb Qc Qz Q12 Qt";

int64_t edge_fn(int ax, int ay, int bx, int by, int px, int py) {
    return static_cast<int64_t>(bx - ax) * (py - ay) - static_cast<int64_t>(by - ay) * (px - ax);
}

// Qhull's error text goes to a FILE*; collect it in memory for the Error message.
class MemFile {
public:
    MemFile() : f_(open_memstream(&buf_, &size_)) {}
    ~MemFile() {
        if (f_) std::fclose(f_);
        std::free(buf_);
    }
    MemFile(const MemFile&) = delete;
    MemFile& operator=(const MemFile&) = delete;
    FILE* get() const { return f_; }
    std::string text() {
        if (!f_) return "";
        std::fflush(f_);
        return std::string(buf_, size_);
    }

private:
    char* buf_ = nullptr;
    size_t size_ = 0;
    FILE* f_;
};

// Owns a qhT and frees Qhull's memory on every exit path.
struct QhullRun {
    qhT qh;
    explicit QhullRun(FILE* err) { qh_zero(&qh, err); }
    ~QhullRun() {
        int curlong = 0, totlong = 0;
        qh_freeqhull(&qh, !qh_ALL);
        qh_memfreeshort(&qh, &curlong, &totlong);
    }
    QhullRun(const QhullRun&) = delete;
    QhullRun& operator=(const QhullRun&) = delete;
};

}  // namespace

Triangulation delaunay_triangulate(const ProjectedPoints& pts, int width, int height) {
    require(width > 0 && height > 0 && static_cast<int64_t>(width) * height <= (1 << 26),
            "delaunay_triangulate: image size must be positive and at most 2^26 pixels, got " + std::to_string(width) +
                "x" + std::to_string(height));
    require(pts.u.size() == pts.size() && pts.v.size() == pts.size(),
            "delaunay_triangulate: ProjectedPoints u/v/depth sizes differ");
    require(pts.size() <= static_cast<size_t>(1) << 30, "delaunay_triangulate: too many points");

    // Every point, in input order, duplicates included: SciPy hands Qhull exactly this list, and
    // Qhull's result (which co-circular split, which coincident duplicate) depends on it.
    Triangulation tri;
    const size_t n = pts.size();
    tri.px.resize(n);
    tri.py.resize(n);
    tri.depth = pts.depth;
    std::vector<coordT> coords(2 * n);
    for (size_t i = 0; i < n; ++i) {
        const int u = pts.u[i], v = pts.v[i];
        require(u >= 0 && u < width && v >= 0 && v < height,
                "delaunay_triangulate: point " + std::to_string(i) + " lies outside the image");
        tri.px[i] = static_cast<float>(u);
        tri.py[i] = static_cast<float>(v);
        coords[2 * i] = v;  // SciPy's points are (v, u): coordinate order matters to Qhull
        coords[2 * i + 1] = u;
    }

    // Fewer than 3 distinct positions or all on one line: no triangle, the dense map is all zero
    // (SciPy raises QhullError "initial simplex is flat" there). Decided exactly, before Qhull.
    size_t second = 0;
    while (second < n && pts.u[second] == pts.u[0] && pts.v[second] == pts.v[0]) ++second;
    bool flat = true;
    for (size_t i = second + 1; i < n && flat; ++i)
        flat = edge_fn(pts.u[0], pts.v[0], pts.u[second], pts.v[second], pts.u[i], pts.v[i]) == 0;
    if (second >= n || flat) return tri;

    MemFile err;
    if (!err.get()) throw Error("delaunay_triangulate: cannot open a memory stream for Qhull's messages");
    auto run = std::make_unique<QhullRun>(err.get());
    qhT* qh = &run->qh;
    char command[sizeof kQhullCommand];
    std::copy(std::begin(kQhullCommand), std::end(kQhullCommand), command);
    const int exitcode = qh_new_qhull(qh, 2, static_cast<int>(n), coords.data(), False, command, nullptr, err.get());
    if (exitcode != 0)
        throw Error("delaunay_triangulate: Qhull failed on " + std::to_string(n) + " points (exit code " +
                    std::to_string(exitcode) + "): " + err.text());

    facetT* facet;
    FORALLfacets {
        if (facet->upperdelaunay) continue;  // the lower hull of the lifted points is the triangulation
        std::array<int, 3> ids{};
        int k = 0;
        vertexT *vertex, **vertexp;
        FOREACHvertex_(facet->vertices) {
            if (k < 3) ids[k] = qh_pointid(qh, vertex->point);
            ++k;
        }
        if (k != 3)
            throw Error("delaunay_triangulate: Qhull returned a non-triangular facet (" + std::to_string(k) +
                        " vertices)");
        if (ids[0] < 0 || ids[1] < 0 || ids[2] < 0 || static_cast<size_t>(std::max({ids[0], ids[1], ids[2]})) >= n)
            continue;  // touches Qz's point at infinity (not expected for lower facets)
        const int64_t area2 =
            edge_fn(pts.u[ids[0]], pts.v[ids[0]], pts.u[ids[1]], pts.v[ids[1]], pts.u[ids[2]], pts.v[ids[2]]);
        if (area2 == 0) continue;                  // Qt may emit zero-area triangles: they cover nothing
        if (area2 < 0) std::swap(ids[1], ids[2]);  // counter-clockwise in (x = u, y = v)
        // Rotate so the smallest index comes first (orientation preserved), for a canonical order.
        while (ids[0] > ids[1] || ids[0] > ids[2]) ids = {ids[1], ids[2], ids[0]};
        tri.triangles.push_back(ids);
    }
    run.reset();
    std::sort(tri.triangles.begin(), tri.triangles.end());

    // Sanity check: the triangles tile the convex hull exactly (integer areas).
    std::vector<cv::Point> pix(n), hull;
    for (size_t i = 0; i < n; ++i) pix[i] = cv::Point(pts.u[i], pts.v[i]);
    cv::convexHull(pix, hull);
    int64_t hull_area2 = 0;
    for (size_t i = 0; i < hull.size(); ++i) {
        const cv::Point& a = hull[i];
        const cv::Point& b = hull[(i + 1) % hull.size()];
        hull_area2 += static_cast<int64_t>(a.x) * b.y - static_cast<int64_t>(b.x) * a.y;
    }
    hull_area2 = hull_area2 < 0 ? -hull_area2 : hull_area2;
    int64_t area2 = 0;
    for (const auto& t : tri.triangles)
        area2 += edge_fn(pts.u[t[0]], pts.v[t[0]], pts.u[t[1]], pts.v[t[1]], pts.u[t[2]], pts.v[t[2]]);
    if (area2 != hull_area2)
        throw Error("delaunay_triangulate: Qhull's triangles cover twice-area " + std::to_string(area2) +
                    ", the convex hull of the " + std::to_string(n) + " points " + std::to_string(hull_area2));
    return tri;
}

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
                out.data[pix] =
                    ((static_cast<float>(e0) * da + static_cast<float>(e1) * db) + static_cast<float>(e2) * dc) / farea;
            }
    }
    return out;
}

Tensor dense_depth(const ProjectedPoints& points, int width, int height) {
    return rasterize_triangulation(delaunay_triangulate(points, width, height), width, height);
}

}  // namespace offnet
