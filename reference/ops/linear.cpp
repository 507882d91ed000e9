#include <Eigen/Dense>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

Tensor linear(const Tensor& x, const Tensor& w, const Tensor* bias, const Tensor* residual, bool relu) {
    require(w.rank() == 2, "ref::linear: weight must be [N, K], got " + w.shape_str());
    const int64_t n = w.shape[0], k = w.shape[1];
    require(x.rank() >= 1 && x.shape.back() == k, "ref::linear: input " + x.shape_str() + " does not end in K");
    const int64_t m = x.numel() / k;
    std::vector<int64_t> out_shape = x.shape;
    out_shape.back() = n;
    Tensor y(out_shape);
    Eigen::Map<const RowMatrix> X(x.ptr(), m, k);
    Eigen::Map<const RowMatrix> W(w.ptr(), n, k);
    Eigen::Map<RowMatrix> Y(y.ptr(), m, n);
    Y.noalias() = X * W.transpose();
    if (bias) {
        require(bias->numel() == n, "ref::linear: bias must have N values");
        Y.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(bias->ptr(), n);
    }
    if (residual) {
        require(residual->numel() == m * n, "ref::linear: residual must be M x N");
        Y += Eigen::Map<const RowMatrix>(residual->ptr(), m, n);
    }
    if (relu) Y = Y.cwiseMax(0.0f);
    return y;
}

}  // namespace offnet::ref
