#include "core/tensor_check.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace offnet::check {

namespace {
std::vector<int64_t> without_leading_ones(const std::vector<int64_t>& s) {
    size_t i = 0;
    while (i + 1 < s.size() && s[i] == 1) ++i;
    return {s.begin() + static_cast<std::ptrdiff_t>(i), s.end()};
}
}  // namespace

bool same_shape(const Tensor& a, const Tensor& b) {
    return a.numel() == b.numel() && without_leading_ones(a.shape) == without_leading_ones(b.shape);
}

std::string Comparison::summary() const {
    std::ostringstream s;
    if (!shape_ok) {
        s << "SHAPE MISMATCH: got " << got_shape << ", reference " << want_shape;
        return s.str();
    }
    s << "n=" << count << " max_abs=" << max_abs << " max_rel=" << max_rel << " nmse=" << nmse
      << " violations=" << violations << " worst_index=" << worst_index;
    return s.str();
}

double Comparison::margin(const Tolerance& t) const {
    if (!shape_ok) return INFINITY;
    const double nmse_share = nmse > 0 ? (t.nmse > 0 ? nmse / t.nmse : INFINITY) : 0.0;
    return std::max(worst_ratio, nmse_share);
}

Comparison compare(const Tensor& got, const Tensor& want, const Tolerance& tol) {
    Comparison c;
    c.count = want.numel();
    if (!same_shape(got, want)) {
        c.shape_ok = false;
        c.got_shape = got.shape_str();
        c.want_shape = want.shape_str();
        c.violations = std::max<int64_t>(1, c.count);
        return c;
    }
    double err2 = 0, ref2 = 0, worst = -1;
    bool infinite_error = false;
    for (int64_t i = 0; i < c.count; ++i) {
        const double a = got.data[i], b = want.data[i];
        double d;
        if (std::isfinite(a) && std::isfinite(b)) {
            d = std::fabs(a - b);
        } else {
            const bool identical = (std::isnan(a) && std::isnan(b)) || a == b;  // a == b: the same infinity
            d = identical ? 0.0 : INFINITY;
        }
        const double ref_mag = std::isfinite(b) ? std::fabs(b) : 0.0;
        c.max_abs = std::max(c.max_abs, d);
        if (ref_mag > tol.abs) c.max_rel = std::max(c.max_rel, d / ref_mag);
        const double bound = tol.abs + tol.rel * ref_mag;
        if (!(d <= bound)) ++c.violations;
        if (d > 0) c.worst_ratio = std::max(c.worst_ratio, bound > 0 ? d / bound : INFINITY);
        if (d > worst) {
            worst = d;
            c.worst_index = i;
        }
        if (std::isfinite(d))
            err2 += d * d;
        else
            infinite_error = true;
        ref2 += ref_mag * ref_mag;
    }
    c.nmse = infinite_error ? INFINITY : ref2 > 0 ? err2 / ref2 : err2;
    return c;
}

}  // namespace offnet::check
