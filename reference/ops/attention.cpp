#include <Eigen/Dense>
#include <cmath>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Processes queries in blocks so that at most block x M scores exist at a time (M*N would be
// 198 MB at stage 1 of a 1280x704 frame).
Tensor attention(const Tensor& q, const Tensor& k, const Tensor& v, int heads) {
    require(q.rank() == 2 && k.rank() == 2 && v.rank() == 2, "ref::attention: q, k, v must be 2-D");
    const int64_t n = q.shape[0], c = q.shape[1], m = k.shape[0];
    require(k.shape[1] == c && v.shape[0] == m && v.shape[1] == c && heads >= 1 && c % heads == 0,
            "ref::attention: shapes q " + q.shape_str() + " k " + k.shape_str() + " v " + v.shape_str());
    const int64_t d = c / heads;
    const float scale = static_cast<float>(1.0 / std::sqrt(double(d)));
    Tensor out({n, c});
    Eigen::Map<const RowMatrix> Q(q.ptr(), n, c), K(k.ptr(), m, c), V(v.ptr(), m, c);
    Eigen::Map<RowMatrix> O(out.ptr(), n, c);
    const int64_t block = 1024;
    for (int64_t h = 0; h < heads; ++h)
        for (int64_t n0 = 0; n0 < n; n0 += block) {
            const int64_t nb = std::min(block, n - n0);
            RowMatrix s = (Q.block(n0, h * d, nb, d) * K.block(0, h * d, m, d).transpose()) * scale;
            Eigen::VectorXf mx = s.rowwise().maxCoeff();
            s = (s.colwise() - mx).array().exp().matrix();
            Eigen::VectorXf sum = s.rowwise().sum();
            RowMatrix o = s * V.block(0, h * d, m, d);
            O.block(n0, h * d, nb, d) = o.array().colwise() / sum.array();
        }
    return out;
}

}  // namespace offnet::ref
