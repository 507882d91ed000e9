#include "support/compare.hpp"

#include <cmath>
#include <sstream>

namespace offnet::test {

std::string Comparison::summary() const {
    std::ostringstream s;
    s << "n=" << count << " max_abs=" << max_abs << " max_rel=" << max_rel << " nmse=" << nmse
      << " violations=" << violations << " worst_index=" << worst_index << (shape_ok ? "" : " SHAPE MISMATCH");
    return s.str();
}

Comparison compare(const Tensor& got, const Tensor& want, const Tolerance& tol) {
    Comparison c;
    c.count = want.numel();
    if (got.numel() != want.numel()) {
        c.shape_ok = false;
        return c;
    }
    double err2 = 0, ref2 = 0, worst = -1;
    for (int64_t i = 0; i < want.numel(); ++i) {
        double a = got.data[i], b = want.data[i];
        double d = std::fabs(a - b);
        if (!std::isfinite(a) || !std::isfinite(b)) d = (std::isnan(a) && std::isnan(b)) || a == b ? 0 : INFINITY;
        double r = d / std::max(std::fabs(b), 1e-30);
        c.max_abs = std::max(c.max_abs, d);
        if (std::fabs(b) > tol.abs) c.max_rel = std::max(c.max_rel, r);
        if (!(d <= tol.abs + tol.rel * std::fabs(b))) ++c.violations;
        if (d > worst) {
            worst = d;
            c.worst_index = i;
        }
        if (std::isfinite(d)) err2 += d * d;
        ref2 += b * b;
    }
    c.nmse = ref2 > 0 ? err2 / ref2 : err2;
    return c;
}

}  // namespace offnet::test
