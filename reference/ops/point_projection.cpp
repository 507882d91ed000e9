// CPU reference of the LiDAR -> image projection and sparse depth (spec section 4).
#include <cmath>

#include "offnet/error.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet {
namespace {

// 3x4 (row-major) = A (3x3 or 3x4 with implicit [0 0 0 1] row) composition helpers, float64.
using Mat34 = std::array<double, 12>;

Mat34 mul34(const Mat34& a, const Mat34& b) {  // a * b, both treated as 4x4 with last row e4
    Mat34 r{};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) {
            double s = (j == 3) ? a[i * 4 + 3] : 0.0;
            for (int k = 0; k < 3; ++k) s += a[i * 4 + k] * b[k * 4 + j];
            r[i * 4 + j] = s;
        }
    return r;
}

Mat34 from33(const std::array<double, 9>& m, double t0 = 0, double t1 = 0, double t2 = 0) {
    return {m[0], m[1], m[2], t0, m[3], m[4], m[5], t1, m[6], m[7], m[8], t2};
}

void check_size(int width, int height, const char* who) {
    require(width > 0 && height > 0 && width <= 65536 && height <= 65536,
            std::string(who) + ": image size must be positive, got " + std::to_string(width) + "x" +
                std::to_string(height));
}

}  // namespace

ProjectionParams orfd_projection(const OrfdCalib& c, int width, int height) {
    check_size(width, height, "orfd_projection");
    const Mat34 car_from_lidar = from33(c.lidar_R, c.lidar_T[0], c.lidar_T[1], c.lidar_T[2]);
    const Mat34 cam_from_car = {c.RT[0], c.RT[1], c.RT[2], c.RT[3], c.RT[4],  c.RT[5],
                                c.RT[6], c.RT[7], c.RT[8], c.RT[9], c.RT[10], c.RT[11]};
    const Mat34 m = mul34(from33(c.K), mul34(cam_from_car, car_from_lidar));
    ProjectionParams p{};
    for (int i = 0; i < 12; ++i) p.M[i] = static_cast<float>(m[i]);
    // p_car.y = row 1 of [lidar_R | lidar_T] applied to the point.
    p.keep_row[0] = static_cast<float>(c.lidar_R[3]);
    p.keep_row[1] = static_cast<float>(c.lidar_R[4]);
    p.keep_row[2] = static_cast<float>(c.lidar_R[5]);
    p.keep_row[3] = static_cast<float>(c.lidar_T[1]);
    p.width = width;
    p.height = height;
    return p;
}

ProjectionParams kitti_projection(const KittiCalib& c, int width, int height) {
    check_size(width, height, "kitti_projection");
    const Mat34 m = mul34(c.P2, mul34(from33(c.R0_rect), c.Tr_velo_to_cam));
    ProjectionParams p{};
    for (int i = 0; i < 12; ++i) p.M[i] = static_cast<float>(m[i]);
    p.keep_row[0] = 1.0f;  // x >= 0: x is forward in the velodyne frame
    p.keep_row[1] = p.keep_row[2] = p.keep_row[3] = 0.0f;
    p.width = width;
    p.height = height;
    return p;
}

ProjectionParams camera_projection(const CameraYaml& c, int width, int height) {
    check_size(width, height, "camera_projection");
    const Mat34 cam_from_lidar = {c.lidar_to_camera[0], c.lidar_to_camera[1],  c.lidar_to_camera[2],
                                  c.lidar_to_camera[3], c.lidar_to_camera[4],  c.lidar_to_camera[5],
                                  c.lidar_to_camera[6], c.lidar_to_camera[7],  c.lidar_to_camera[8],
                                  c.lidar_to_camera[9], c.lidar_to_camera[10], c.lidar_to_camera[11]};
    Mat34 m = mul34(c.P, cam_from_lidar);
    // project_points subtracts 1 from round(su / s) (the published loaders' convention); adding
    // s to su and sv, in double before the float conversion, gives round(u) instead.
    for (size_t k = 0; k < 4; ++k) {
        m[k] += m[8 + k];
        m[4 + k] += m[8 + k];
    }
    ProjectionParams p{};
    for (int i = 0; i < 12; ++i) p.M[i] = static_cast<float>(m[i]);
    p.keep_row[0] = p.keep_row[1] = p.keep_row[2] = p.keep_row[3] = 0.0f;  // keep = 0 >= 0: all
    p.width = width;
    p.height = height;
    return p;
}

ProjectedPoints project_points(const PointCloud& cloud, const ProjectionParams& pp) {
    check_size(pp.width, pp.height, "project_points");
    require(cloud.xyz.size() % 3 == 0, "project_points: PointCloud.xyz size is not a multiple of 3");
    ProjectedPoints out;
    const float* M = pp.M;
    const float* k = pp.keep_row;
    const float fw = static_cast<float>(pp.width), fh = static_cast<float>(pp.height);
    for (size_t i = 0; i < cloud.size(); ++i) {
        const float x = cloud.xyz[3 * i], y = cloud.xyz[3 * i + 1], z = cloud.xyz[3 * i + 2];
        // Fixed order ((a*x + b*y) + c*z) + d, no FMA: the shader must do the same (`precise`).
        const float keep = ((k[0] * x + k[1] * y) + k[2] * z) + k[3];
        if (!(keep >= 0.0f)) continue;
        const float su = ((M[0] * x + M[1] * y) + M[2] * z) + M[3];
        const float sv = ((M[4] * x + M[5] * y) + M[6] * z) + M[7];
        const float s = ((M[8] * x + M[9] * y) + M[10] * z) + M[11];
        if (!(s > 0.0f)) continue;
        // nearbyint in the default rounding mode is round-half-to-even (GLSL roundEven).
        const float uf = std::nearbyint(su / s) - 1.0f;
        const float vf = std::nearbyint(sv / s) - 1.0f;
        // Bounds are tested on the float before converting, so a huge su/s cannot overflow int.
        if (!(uf >= 0.0f && uf < fw && vf >= 0.0f && vf < fh)) continue;
        out.u.push_back(static_cast<int>(uf));
        out.v.push_back(static_cast<int>(vf));
        out.depth.push_back(s);
        out.source.push_back(static_cast<int>(i));
    }
    return out;
}

Tensor sparse_depth(const ProjectedPoints& pts, int width, int height) {
    check_size(width, height, "sparse_depth");
    require(pts.u.size() == pts.size() && pts.v.size() == pts.size(),
            "sparse_depth: ProjectedPoints u/v/depth sizes differ");
    Tensor t({height, width});
    for (size_t i = 0; i < pts.size(); ++i) {
        require(pts.u[i] >= 0 && pts.u[i] < width && pts.v[i] >= 0 && pts.v[i] < height,
                "sparse_depth: point " + std::to_string(i) + " lies outside the " + std::to_string(width) + "x" +
                    std::to_string(height) + " image");
        float& d = t.data[static_cast<size_t>(pts.v[i]) * width + pts.u[i]];
        if (d == 0.0f || pts.depth[i] < d) d = pts.depth[i];
    }
    return t;
}

}  // namespace offnet
