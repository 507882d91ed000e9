// CPU references of the sensor pipeline (spec sections 1, 3, 4): LiDAR projection, sparse and
// dense depth, SNE surface normals, input preparation. Each is written as plain per-point or
// per-pixel float32 loops in the spec's operation order, so that a compute shader can mirror it
// line for line and agree with it exactly (or to a stated tolerance where GPU transcendentals
// differ).
#pragma once
#include <array>
#include <string>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// ---------------------------------------------------------------- LiDAR projection (section 4)

// One affine map from LiDAR coordinates to homogeneous pixel coordinates plus the spec's filters.
// Both datasets reduce to this form:
//   keep   if keep_row . [x y z 1] >= 0        (ORFD: p_car.y >= 0; KITTI: x >= 0)
//   (su, sv, s) = M * [x y z 1]                (M composed in float64, then stored as float32)
//   u = roundEven(su / s) - 1, v = roundEven(sv / s) - 1   (all float32)
//   keep   if s > 0 and 0 <= u < width and 0 <= v < height; depth = s
// Precision: the per-point math is float32 in a fixed order (below), without fused multiply-add
// (a shader must mark these `precise`). NumPy's reference does every step in float64 and
// separately (R, T, K applied one after the other); tests/test_sensor_ref.cpp counts the points
// that land on another pixel because of that: 2, 0 and 2 of about 20k kept points on the three
// KITTI scans (su/s within float rounding of a half-integer), none kept/dropped differently;
// depth differs by at most 2.4e-7 relative.
struct ProjectionParams {
    float M[12];        // 3x4 row-major: pixel-homogeneous from LiDAR, K included
    float keep_row[4];  // linear pre-filter on the LiDAR point (see above)
    int width = 0, height = 0;
};

ProjectionParams orfd_projection(const OrfdCalib& calib, int width = 1280, int height = 720);
ProjectionParams kitti_projection(const KittiCalib& calib, int width, int height);
// A ROS-style camera (read_camera_yaml): every point in front of the camera is kept (no keep
// row); the pixel is round-half-even(su/s) with 0-based pixel centres, i.e. without the published
// ORFD/KITTI code's "- 1" (M's first two rows have its third row added to cancel it).
ProjectionParams camera_projection(const CameraYaml& camera, int width, int height);

struct ProjectedPoints {
    std::vector<int> u, v;     // integer pixel column/row, in range
    std::vector<float> depth;  // s (the camera-frame z), > 0
    std::vector<int> source;   // index of the point in the PointCloud it came from
    size_t size() const { return depth.size(); }
};

// Points are kept in scan order.
ProjectedPoints project_points(const PointCloud& cloud, const ProjectionParams& params);

// HxW: the smallest depth among points landing on each pixel, 0 where none.
Tensor sparse_depth(const ProjectedPoints& points, int width, int height);

// ---------------------------------------------------------------- dense depth (section 4)

// Delaunay triangulation of the integer pixel positions by Qhull with scipy.spatial.Delaunay's
// options ("d Qbb Qc Qz Q12 Qt"), fed exactly what SciPy's LinearNDInterpolator feeds it: every
// point in input order (scan order from project_points), duplicates kept, as (v, u). Where 4+
// points are co-circular the triangulation is not unique; this makes the ties break as in SciPy.
// px/py/depth hold every input point (index i = input point i); of coincident points only the
// one Qhull took as a vertex is referenced (Qc), as in SciPy (not necessarily the smallest
// depth: sparse_depth's rule differs). Triangles are counter-clockwise in (x=u, y=v) with their
// smallest vertex index first, sorted lexicographically, zero-area ones dropped; their union is
// checked to be the convex hull (Error otherwise). Fewer than 3 distinct positions, or all on
// one line: no triangles (SciPy raises QhullError there; the dense map is then all zero).
struct Triangulation {
    std::vector<std::array<int, 3>> triangles;  // indices into px/py/depth
    std::vector<float> px, py, depth;           // px = u, py = v (integers stored as float)
};

Triangulation delaunay_triangulate(const ProjectedPoints& points, int width, int height);

// Barycentric interpolation of depth at every pixel centre (integer u, v) inside a triangle,
// 0 outside all triangles. A pixel on an edge or vertex shared by several triangles belongs to
// the one with the smallest index in `triangles` (a shader: atomicMin of the triangle index per
// pixel, then interpolate). Inside test is exact integer arithmetic; interpolation is float32:
//   e0 = edge(b, c, p), e1 = edge(c, a, p), e2 = edge(a, b, p), area = e0 + e1 + e2 (ints)
//   depth = (float(e0) * da + float(e1) * db + float(e2) * dc) / float(area)
Tensor rasterize_triangulation(const Triangulation& tri, int width, int height);

// Convenience: delaunay_triangulate + rasterize_triangulation (SciPy's
// LinearNDInterpolator(points (v, u), depth, fill_value=0) evaluated on the pixel grid).
Tensor dense_depth(const ProjectedPoints& points, int width, int height);

// ---------------------------------------------------------------- SNE normals (section 3)

// How the gradients Gu, Gv of D = 1/Z are formed.
enum class SneGradient {
    // The published code (ORFD's and SNE-RoadSeg's sne_model.py): F.conv2d with 3x3 kernels, so a
    // zero tap times D = +inf is NaN and every pixel with a zero-depth pixel anywhere in its 3x3
    // window (inside the image) is the (0, 0, -1) fallback.
    Conv2d,
    // Only the two non-zero taps, D(v,u+1) - D(v,u-1) and D(v+1,u) - D(v-1,u): the engine's
    // earlier reading; differs from Conv2d on ~0.015% of the pixels of an ORFD frame.
    TwoTap,
};

struct SneOptions {
    SneGradient gradient = SneGradient::Conv2d;
    // SNE-RoadSeg's original SNE (KITTI road, depth in mm / 1000): `Z[Y <= 0] = 0; Y[Y <= 0] = 0`
    // before D = 1/Z (X is left as computed from the depth). ORFD's copy (OFF-Net) omits it.
    bool mask_nonpositive_y = false;
};

// depth_hw: HxW float32 metres, finite and >= 0 (0 = no data). Returns 3xHxW (nx, ny, nz).
// shift_cy_by_8: the published ORFD loader's cy = K12 - 8 quirk (true for ORFD, false for KITTI
// road). The shift is applied in float32: cy = intr.cy - 8.0f.
// opts: defaults are OFF-Net's (ORFD) published SNE; SNE-RoadSeg on KITTI road sets
// mask_nonpositive_y (and shift_cy_by_8 = false).
Tensor sne_normals_ref(const Tensor& depth_hw, CameraIntrinsics intr, bool shift_cy_by_8 = true, SneOptions opts = {});

// ---------------------------------------------------------------- network inputs (section 1)

// uint8 cv::resize INTER_LINEAR to width x height, then / 255 -> 1x3xHxW float32, RGB order.
Tensor prepare_rgb(const ImageU8& rgb, int width, int height);

// 3xHxW (or 1x3xHxW) float32 normals -> cv::resize INTER_LINEAR (float32, 3 channels) -> 1x3xHxW.
Tensor resize_normals(const Tensor& normals, int width, int height);

// (n + 1) / 2 * 255, rounded and clamped -> 8-bit RGB picture (channel order nx, ny, nz).
ImageU8 normals_to_rgb_image(const Tensor& normals);
// Writes an ImageU8 (RGB) as PNG.
void write_rgb_png(const std::string& path, const ImageU8& image);

}  // namespace offnet
OFFNET_PUBLIC_END
