#include <Eigen/Dense>
#include <algorithm>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Tensor conv2d_im2col(const Tensor& x, const Tensor& w, const Tensor* bias, const Conv2dOptions& o) {
    require(x.rank() == 3 || (x.rank() == 4 && x.shape[0] == 1),
            "ref::conv2d_im2col: input must be [1,C,H,W], got " + x.shape_str());
    require(w.rank() == 4 && o.groups == 1 && w.shape[1] == x.dim(-3),
            "ref::conv2d_im2col: weight " + w.shape_str() + " does not fit input " + x.shape_str() + " (groups 1)");
    const int64_t cin = x.dim(-3), h = x.dim(-2), wd = x.dim(-1);
    const int64_t cout = w.shape[0], kh = w.shape[2], kw = w.shape[3];
    const int64_t oh = (h + 2 * o.pad_y - kh) / o.stride_y + 1, ow = (wd + 2 * o.pad_x - kw) / o.stride_x + 1;
    require(oh >= 1 && ow >= 1, "ref::conv2d_im2col: input smaller than the kernel");
    require(!bias || bias->numel() == cout, "ref::conv2d_im2col: bias must have Cout values");
    const int64_t k = cin * kh * kw;
    Tensor y({1, cout, oh, ow});
    // Output rows per chunk: the im2col block [K, rows * OW] stays under 64M floats.
    const int64_t rows_per_chunk = std::max<int64_t>(1, (int64_t(1) << 26) / (k * ow));
    Eigen::Map<const RowMatrix> W(w.ptr(), cout, k);
    RowMatrix col;
    for (int64_t oy0 = 0; oy0 < oh; oy0 += rows_per_chunk) {
        const int64_t rows = std::min(rows_per_chunk, oh - oy0), npix = rows * ow;
        col.setZero(k, npix);
        for (int64_t ci = 0; ci < cin; ++ci)
            for (int64_t ky = 0; ky < kh; ++ky)
                for (int64_t kx = 0; kx < kw; ++kx) {
                    float* dst = col.data() + ((ci * kh + ky) * kw + kx) * npix;
                    for (int64_t r = 0; r < rows; ++r) {
                        const int64_t iy = (oy0 + r) * o.stride_y + ky - o.pad_y;
                        if (iy < 0 || iy >= h) continue;
                        const float* src = x.ptr() + (ci * h + iy) * wd;
                        for (int64_t ox = 0; ox < ow; ++ox) {
                            const int64_t ix = ox * o.stride_x + kx - o.pad_x;
                            if (ix >= 0 && ix < wd) dst[r * ow + ox] = src[ix];
                        }
                    }
                }
        Eigen::Map<RowMatrix, 0, Eigen::OuterStride<>> Y(y.ptr() + oy0 * ow, cout, npix, Eigen::OuterStride<>(oh * ow));
        Y.noalias() = W * col;
        if (bias) Y.colwise() += Eigen::Map<const Eigen::VectorXf>(bias->ptr(), cout);
    }
    return y;
}

}  // namespace offnet::ref
