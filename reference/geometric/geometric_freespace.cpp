// Geometric freespace baseline: RANSAC ground plane on the back-projected dense depth, per-pixel
// normal/height tests against it, and a 4-connected flood fill from the area just in front of
// the vehicle (so ground seen behind an obstacle wall, or a flat roof, is not "free").
#include <algorithm>
#include <cmath>
#include <deque>
#include <random>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/geometric.hpp"

namespace offnet {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

void check_params(const GeometricParams& p) {
    require(p.max_angle_deg > 0 && p.max_angle_deg <= 90, "GeometricParams: max_angle_deg must be in (0, 90]");
    require(p.max_height_m > 0, "GeometricParams: max_height_m must be > 0");
    require(p.ransac_iterations > 0 && p.ransac_iterations <= kMaxRansacIterations,
            "GeometricParams: ransac_iterations must be in 1.." + std::to_string(kMaxRansacIterations));
    require(p.inlier_dist_m > 0, "GeometricParams: inlier_dist_m must be > 0");
    require(p.sample_stride >= 1, "GeometricParams: sample_stride must be >= 1");
    require(p.max_range_m > 0, "GeometricParams: max_range_m must be > 0");
    require(p.min_ground_row_frac >= 0 && p.min_ground_row_frac < 1,
            "GeometricParams: min_ground_row_frac must be in [0, 1)");
    require(p.max_plane_tilt_deg > 0 && p.max_plane_tilt_deg <= 90,
            "GeometricParams: max_plane_tilt_deg must be in (0, 90]");
    require(p.seed_height_frac > 0 && p.seed_height_frac <= 1 && p.seed_width_frac > 0 && p.seed_width_frac <= 1,
            "GeometricParams: seed_height_frac and seed_width_frac must be in (0, 1]");
}

void check_depth(const Tensor& depth, CameraIntrinsics intr, const char* who) {
    require(depth.rank() == 2 && depth.dim(0) > 0 && depth.dim(1) > 0,
            std::string(who) + ": expected an H x W depth tensor, got " + depth.shape_str());
    require(std::isfinite(intr.fx) && std::isfinite(intr.fy) && std::isfinite(intr.cx) && std::isfinite(intr.cy) &&
                intr.fx > 0 && intr.fy > 0,
            std::string(who) + ": intrinsics must be finite with fx, fy > 0");
    for (float z : depth.data)
        require(std::isfinite(z) && z >= 0, std::string(who) + ": depth must be finite and >= 0");
}

Eigen::Vector3d back_project(float z, int u, int v, CameraIntrinsics k) {
    return {z * (u - static_cast<double>(k.cx)) / k.fx, z * (v - static_cast<double>(k.cy)) / k.fy,
            static_cast<double>(z)};
}

// Orients n up (camera y points down) and sets d from a point on the plane.
void set_plane(GroundPlane& pl, Eigen::Vector3d n, const Eigen::Vector3d& on_plane) {
    if (n.y() > 0) n = -n;
    pl.n[0] = n.x();
    pl.n[1] = n.y();
    pl.n[2] = n.z();
    pl.d = -n.dot(on_plane);
}

double distance(const GroundPlane& pl, const Eigen::Vector3d& p) {
    return pl.n[0] * p.x() + pl.n[1] * p.y() + pl.n[2] * p.z() + pl.d;
}

}  // namespace

GroundPlane fit_ground_plane(const Tensor& depth_hw, CameraIntrinsics intr, const GeometricParams& params) {
    check_params(params);
    check_depth(depth_hw, intr, "fit_ground_plane");
    const int H = static_cast<int>(depth_hw.dim(0)), W = static_cast<int>(depth_hw.dim(1));
    std::vector<Eigen::Vector3d> pts;
    const int v0 = static_cast<int>(std::floor(params.min_ground_row_frac * H));
    for (int v = v0; v < H; v += params.sample_stride)
        for (int u = 0; u < W; u += params.sample_stride) {
            const float z = depth_hw.data[static_cast<size_t>(v) * W + u];
            if (z > 0 && z <= params.max_range_m) pts.push_back(back_project(z, u, v, intr));
        }
    GroundPlane best;
    if (pts.size() < 3) return best;  // found = false

    // RANSAC. Indices come straight from mt19937 output (its sequence is fixed by the standard;
    // uniform_int_distribution's mapping is not), so the fit is the same on every platform.
    std::mt19937 rng(params.seed);
    const double cos_tilt = std::cos(params.max_plane_tilt_deg * kDegToRad);
    const uint32_t n = static_cast<uint32_t>(pts.size());
    size_t best_count = 0;
    for (int it = 0; it < params.ransac_iterations; ++it) {
        const uint32_t a = rng() % n, b = rng() % n, c = rng() % n;
        if (a == b || b == c || a == c) continue;
        Eigen::Vector3d nrm = (pts[b] - pts[a]).cross(pts[c] - pts[a]);
        const double len = nrm.norm();
        if (!(len > 1e-12)) continue;  // collinear sample
        nrm /= len;
        GroundPlane cand;
        set_plane(cand, nrm, pts[a]);
        if (-cand.n[1] < cos_tilt) continue;  // not a ground-like plane
        size_t count = 0;
        for (const auto& p : pts)
            if (std::abs(distance(cand, p)) <= params.inlier_dist_m) ++count;
        if (count > best_count) {  // strictly more: the first best sample wins ties
            best_count = count;
            best = cand;
        }
    }
    if (best_count < 3) return GroundPlane{};

    // Least-squares refit (total least squares: centroid + smallest-eigenvalue direction of the
    // inliers' covariance), twice, re-selecting inliers with the refined plane.
    for (int round = 0; round < 2; ++round) {
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        size_t count = 0;
        for (const auto& p : pts)
            if (std::abs(distance(best, p)) <= params.inlier_dist_m) {
                centroid += p;
                ++count;
            }
        if (count < 3) break;
        centroid /= static_cast<double>(count);
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const auto& p : pts)
            if (std::abs(distance(best, p)) <= params.inlier_dist_m) {
                const Eigen::Vector3d q = p - centroid;
                cov += q * q.transpose();
            }
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        GroundPlane refit;
        set_plane(refit, eig.eigenvectors().col(0), centroid);  // eigenvalues ascending
        refit.inliers = count;
        refit.found = true;
        best = refit;
    }
    best.inliers = 0;
    for (const auto& p : pts)
        if (std::abs(distance(best, p)) <= params.inlier_dist_m) ++best.inliers;
    best.found = best.inliers >= 3;
    return best;
}

GeometricResult geometric_freespace(const Tensor& depth_hw, const Tensor& normals, CameraIntrinsics intr,
                                    const GeometricParams& params) {
    check_params(params);
    check_depth(depth_hw, intr, "geometric_freespace");
    const int H = static_cast<int>(depth_hw.dim(0)), W = static_cast<int>(depth_hw.dim(1));
    const bool shape_ok = (normals.rank() == 3 && normals.dim(0) == 3) ||
                          (normals.rank() == 4 && normals.dim(0) == 1 && normals.dim(1) == 3);
    require(shape_ok && normals.dim(-2) == H && normals.dim(-1) == W,
            "geometric_freespace: normals must be 3 x " + std::to_string(H) + " x " + std::to_string(W) +
                " (the depth's size), got " + normals.shape_str());

    GeometricResult r;
    r.width = W;
    r.height = H;
    const size_t plane_px = static_cast<size_t>(H) * W;
    r.class_map.assign(plane_px, 0);
    r.score.assign(plane_px, 0.0f);
    r.plane = fit_ground_plane(depth_hw, intr, params);
    if (!r.plane.found) return r;

    // Candidates: valid depth, a real SNE normal (not the (0, 0, -1) no-data fallback), normal
    // within max_angle of the plane normal (signed: SNE normals point up, ny <= 0, like n), and
    // the point within max_height of the plane.
    const double cos_max = std::cos(params.max_angle_deg * kDegToRad);
    std::vector<uint8_t> candidate(plane_px, 0);
    std::vector<float> margin(plane_px, 0.0f);
    for (int v = 0; v < H; ++v)
        for (int u = 0; u < W; ++u) {
            const size_t p = static_cast<size_t>(v) * W + u;
            const float z = depth_hw.data[p];
            if (!(z > 0)) continue;
            const double nx = normals.data[p], ny = normals.data[plane_px + p], nz = normals.data[2 * plane_px + p];
            if (!(std::isfinite(nx) && std::isfinite(ny) && std::isfinite(nz))) continue;
            if (nx == 0 && ny == 0 && nz == -1) continue;  // SNE fallback: no normal here
            const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
            if (!(len > 0)) continue;
            const double cosang = (nx * r.plane.n[0] + ny * r.plane.n[1] + nz * r.plane.n[2]) / len;
            if (cosang < cos_max) continue;
            const double height = std::abs(distance(r.plane, back_project(z, u, v, intr)));
            if (height > params.max_height_m) continue;
            candidate[p] = 1;
            const double angle = std::acos(std::min(1.0, cosang)) / kDegToRad;
            margin[p] = static_cast<float>(
                std::max(0.0, std::min(1.0 - angle / params.max_angle_deg, 1.0 - height / params.max_height_m)));
        }

    // 4-connected flood fill from the candidates in the bottom-centre seed region.
    const int v_seed = std::min(H - 1, static_cast<int>(std::floor(H * (1.0f - params.seed_height_frac))));
    const int u_lo = static_cast<int>(std::floor(W * (0.5f - params.seed_width_frac / 2)));
    const int u_hi = std::max(u_lo + 1, static_cast<int>(std::ceil(W * (0.5f + params.seed_width_frac / 2))));
    std::deque<size_t> queue;
    for (int v = v_seed; v < H; ++v)
        for (int u = std::max(0, u_lo); u < std::min(W, u_hi); ++u) {
            const size_t p = static_cast<size_t>(v) * W + u;
            if (candidate[p] && !r.class_map[p]) {
                r.class_map[p] = 1;
                queue.push_back(p);
            }
        }
    while (!queue.empty()) {
        const size_t p = queue.front();
        queue.pop_front();
        const int v = static_cast<int>(p / W), u = static_cast<int>(p % W);
        const size_t nbr[4] = {p - 1, p + 1, p - W, p + W};
        const bool ok[4] = {u > 0, u + 1 < W, v > 0, v + 1 < H};
        for (int k = 0; k < 4; ++k)
            if (ok[k] && candidate[nbr[k]] && !r.class_map[nbr[k]]) {
                r.class_map[nbr[k]] = 1;
                queue.push_back(nbr[k]);
            }
    }
    for (size_t p = 0; p < plane_px; ++p)
        if (r.class_map[p])
            r.score[p] = 0.5f + 0.5f * margin[p];
        else if (candidate[p])
            r.score[p] = 0.49f * margin[p];
    return r;
}

std::vector<uint8_t> class_map_at(const std::vector<uint8_t>& class_map, int width, int height, int w4, int h4) {
    require(width > 0 && height > 0 && class_map.size() == static_cast<size_t>(width) * height,
            "class_map_at: class map must hold height x width = " + std::to_string(height) + " x " +
                std::to_string(width) + " values, got " + std::to_string(class_map.size()));
    require(w4 > 0 && h4 > 0, "class_map_at: target size must be positive");
    const cv::Mat src(height, width, CV_8UC1, const_cast<uint8_t*>(class_map.data()));
    cv::Mat dst;
    cv::resize(src, dst, cv::Size(w4, h4), 0, 0, cv::INTER_NEAREST);
    std::vector<uint8_t> out(static_cast<size_t>(w4) * h4);
    for (int y = 0; y < h4; ++y)
        std::copy(dst.ptr<uint8_t>(y), dst.ptr<uint8_t>(y) + w4, out.begin() + static_cast<size_t>(y) * w4);
    return out;
}

}  // namespace offnet
