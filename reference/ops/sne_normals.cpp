// CPU reference of SNE surface normals (spec section 3), written so a GLSL shader can copy
// sne_pixel() line for line. The spec's formula relies on IEEE inf/NaN propagation (1/0, inf -
// inf, 0 * inf, 0/0, NaN -> 0 replacement); shaders may not (drivers assume finite math), so every
// such case is an explicit branch below that reproduces the IEEE result. The branch analysis:
//
//   Z, X, Y below are what the published code feeds the formula. SneOptions::mask_nonpositive_y:
//   sne-roadseg.md section 2 only names SNE-RoadSeg's "Y <= 0 -> 0" masking, not what is zeroed;
//   its published models/sne_model.py (hlwang1124/SNE-RoadSeg) has `Z[Y <= 0] = 0; Y[Y <= 0] = 0`
//   right after X and Y are computed from the depth as read, and that is what is done here: where
//   Y <= 0, Z and Y become +0 and X keeps its value. Without it Z is the depth as read.
//   D = 1/Z is +inf exactly where an in-image pixel has Z == 0 (outside the image D = 0).
//   (a) SneGradient::Conv2d (the published F.conv2d with 3x3 kernels, the default): every tap
//       multiplies D, and a zero tap times +inf is NaN, so an in-image pixel with Z == 0 anywhere
//       in the 3x3 window (the centre and the diagonals included) makes Gu = Gv = NaN ->
//       phi = NaN -> a = b = NaN -> theta = NaN -> nz = NaN -> fallback (0, 0, -1). Otherwise
//       every D is finite, the zero taps add exact zeros and Gu = D(v,u+1) - D(v,u-1) bit for bit
//       (two non-zero terms: any summation order rounds the same; Gu is never -0 as 0 * D(p) is
//       +0), so the two-tap expression below is what conv2d computes. The published code takes the
//       neighbour differences X(p) - X(q) etc. with conv2d too; with every Z of the window > 0
//       those equal the plain subtractions below, zero signs included (X = +0 only at u == cx).
//   (a') SneGradient::TwoTap (only D(v,u+1) - D(v,u-1), D(v+1,u) - D(v-1,u)): where an in-image
//       4-neighbour has Z == 0:
//       Gu = inf - inf = NaN  -> phi = NaN -> theta = NaN -> nz = NaN -> fallback (0, 0, -1).
//       Gu = +-inf, Gv finite -> every neighbour term has nx_t*Xd = inf*0 = NaN or nz_i = inf,
//       so n = inf and each component is NaN or finite/inf = 0 -> sums all exactly 0 ->
//       theta = -atan(0/0) = NaN -> fallback. Gv infinite: the same with the roles swapped.
//   (b) nx_t == 0 and ny_t == 0: ny_t/nx_t = 0/0 = NaN -> fallback.
//   (c) nx_t == 0, ny_t != 0: ny_t/+0 = +-inf (Gu is never -0: D is never -0), atan = +-pi/2.
//   (d) per neighbour, Zd == 0: nz_i = x/0 is +-inf or NaN, n = inf or NaN, the three
//       components are NaN or 0 -> all replaced by 0: the neighbour contributes nothing.
//       (Zd is +0 then: Z >= 0 is never -0, and x - x = +0.)
//   (e) sz == 0 (always +0: the sums start at +0 and +0 + -0 = +0):
//       numerator 0 -> 0/0 = NaN -> fallback; otherwise +-inf -> theta = -+pi/2.
//   Otherwise all values are finite and the formula is evaluated as written.
// Assumed range (true for depth from uint16 PNGs at 1/256 or 1/1000 m and fx, fy ~ 1e2..1e4):
// no finite intermediate overflows or underflows; the CPU code uses native float ops, so even
// outside that range it matches IEEE evaluation, but a shader then might not.
#include <algorithm>
#include <cmath>

#include "offnet/error.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet {
namespace {

constexpr float kPi = 3.141592657f;         // the published constant, as float32 (= float(pi))
const float kHalfPi = std::atan(INFINITY);  // float32 atan(+inf), what IEEE evaluation yields

// Neighbour order of the sum (float addition is not associative): raster order of the 3x3
// window without its centre, as (dv, du). The PyTorch golden uses the same order.
constexpr int kNbrDv[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
constexpr int kNbrDu[8] = {-1, 0, 1, -1, 1, -1, 0, 1};

struct SneInput {
    const float* Z;  // HxW depth (0 where mask_nonpositive_y masked it)
    const float* X;  // HxW, X = (Z * (u - cx)) / fx   (Z as read)
    const float* Y;  // HxW, Y = (Z * (v - cy)) / fx   (sic: fx; Z as read; 0 where masked)
    int w, h;
    float fx, fy;
    bool conv2d;  // SneGradient::Conv2d
};

// One output pixel. Returns (nx, ny, nz).
void sne_pixel(const SneInput& in, int v, int u, float out[3]) {
    const int w = in.w, h = in.h;
    out[0] = 0.0f;  // fallback (0, 0, -1): where the IEEE formula gives nz = NaN
    out[1] = 0.0f;
    out[2] = -1.0f;

    // Gradients of D = 1/Z. Case (a): conv2d, an in-image pixel of the 3x3 window with Z == 0.
    const bool has_l = u > 0, has_r = u + 1 < w, has_t = v > 0, has_b = v + 1 < h;
    const size_t p = static_cast<size_t>(v) * w + u;
    if (in.conv2d)
        for (int qv = std::max(v - 1, 0); qv <= std::min(v + 1, h - 1); ++qv)
            for (int qu = std::max(u - 1, 0); qu <= std::min(u + 1, w - 1); ++qu)
                if (in.Z[static_cast<size_t>(qv) * w + qu] == 0.0f) return;
    // Case (a'): two-tap, an in-image 4-neighbour with Z == 0 (D = +inf).
    if ((has_l && in.Z[p - 1] == 0.0f) || (has_r && in.Z[p + 1] == 0.0f) || (has_t && in.Z[p - w] == 0.0f) ||
        (has_b && in.Z[p + w] == 0.0f))
        return;
    const float d_l = has_l ? 1.0f / in.Z[p - 1] : 0.0f;
    const float d_r = has_r ? 1.0f / in.Z[p + 1] : 0.0f;
    const float d_t = has_t ? 1.0f / in.Z[p - w] : 0.0f;
    const float d_b = has_b ? 1.0f / in.Z[p + w] : 0.0f;
    const float nx_t = (d_r - d_l) * in.fx;
    const float ny_t = (d_b - d_t) * in.fy;

    // phi = atan(ny_t / nx_t) + pi. Cases (b) and (c).
    if (nx_t == 0.0f && ny_t == 0.0f) return;
    const float at = nx_t == 0.0f ? (ny_t > 0.0f ? kHalfPi : -kHalfPi) : std::atan(ny_t / nx_t);
    const float phi = at + kPi;
    const float a = std::cos(phi), b = std::sin(phi);

    const float Xp = in.X[p], Yp = in.Y[p], Zp = in.Z[p];
    float sx = 0.0f, sy = 0.0f, sz = 0.0f;
    for (int k = 0; k < 8; ++k) {
        const int qv = v + kNbrDv[k], qu = u + kNbrDu[k];
        const bool inside = qv >= 0 && qv < h && qu >= 0 && qu < w;  // outside: X = Y = Z = 0
        const size_t q = inside ? static_cast<size_t>(qv) * w + qu : 0;
        const float Xd = Xp - (inside ? in.X[q] : 0.0f);
        const float Yd = Yp - (inside ? in.Y[q] : 0.0f);
        const float Zd = Zp - (inside ? in.Z[q] : 0.0f);
        if (Zd == 0.0f) continue;  // case (d): contributes (0, 0, 0)
        const float nz_i = (nx_t * Xd + ny_t * Yd) / Zd;
        const float n = std::sqrt((nx_t * nx_t + ny_t * ny_t) + nz_i * nz_i);
        sx += nx_t / n;
        sy += ny_t / n;
        sz += nz_i / n;
    }

    // theta = -atan((sx * a + sy * b) / sz). Case (e).
    const float num = sx * a + sy * b;
    float theta;
    if (sz == 0.0f) {
        if (num == 0.0f) return;
        theta = num > 0.0f ? -kHalfPi : kHalfPi;
    } else {
        theta = -std::atan(num / sz);
    }
    const float st = std::sin(theta);
    float nx = st * a, ny = st * b, nz = std::cos(theta);
    if (ny > 0.0f) {
        nx = -nx;
        ny = -ny;
        nz = -nz;
    }
    out[0] = nx;
    out[1] = ny;
    out[2] = nz;
}

}  // namespace

Tensor sne_normals_ref(const Tensor& depth_hw, CameraIntrinsics intr, bool shift_cy_by_8, SneOptions opts) {
    require(depth_hw.rank() == 2 && depth_hw.dim(0) > 0 && depth_hw.dim(1) > 0,
            "sne_normals_ref: expected an HxW depth tensor, got " + depth_hw.shape_str());
    require(std::isfinite(intr.fx) && std::isfinite(intr.fy) && std::isfinite(intr.cx) && std::isfinite(intr.cy) &&
                intr.fx > 0 && intr.fy > 0,
            "sne_normals_ref: intrinsics must be finite with fx, fy > 0");
    const int h = static_cast<int>(depth_hw.dim(0)), w = static_cast<int>(depth_hw.dim(1));
    for (size_t i = 0; i < depth_hw.data.size(); ++i) {
        const float z = depth_hw.data[i];
        if (!(std::isfinite(z) && z >= 0.0f))
            throw Error("sne_normals_ref: depth must be finite and >= 0 (0 = no data); pixel (" +
                        std::to_string(i / w) + ", " + std::to_string(i % w) + ") is " + std::to_string(z));
    }
    const float fx = intr.fx, cx = intr.cx;
    const float cy = shift_cy_by_8 ? intr.cy - 8.0f : intr.cy;  // published loader's 720->704 shift

    std::vector<float> Z(depth_hw.data), X(depth_hw.data.size()), Y(depth_hw.data.size());
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            const size_t p = static_cast<size_t>(v) * w + u;
            const float z = depth_hw.data[p];
            X[p] = (z * (static_cast<float>(u) - cx)) / fx;
            Y[p] = (z * (static_cast<float>(v) - cy)) / fx;  // sic: fx, as published
            if (opts.mask_nonpositive_y && Y[p] <= 0.0f) {
                Z[p] = 0.0f;  // Z[Y <= 0] = 0 (then D = +inf), then Y[Y <= 0] = 0; X keeps its value
                Y[p] = 0.0f;
            }
        }
    const SneInput in{Z.data(), X.data(), Y.data(), w, h, fx, intr.fy, opts.gradient == SneGradient::Conv2d};
    Tensor out({3, h, w});
    const size_t plane = static_cast<size_t>(h) * w;
    for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) {
            float n[3];
            sne_pixel(in, v, u, n);
            const size_t p = static_cast<size_t>(v) * w + u;
            out.data[p] = n[0];
            out.data[plane + p] = n[1];
            out.data[2 * plane + p] = n[2];
        }
    return out;
}

}  // namespace offnet
