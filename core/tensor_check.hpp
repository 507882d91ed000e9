// The one comparison of a computed tensor with its reference, used by the op tests, the network
// parity tests, `offnet validate` and the sensor comparisons alike (docs/architecture.md).
//
// Per element: |got - want| <= abs + rel * |want| ("abs-or-rel", as ncnn's test), and over the
// whole tensor NMSE = sum (got - want)^2 / sum want^2 <= nmse.
// NaN rule: a non-finite value matches only the identical non-finite value in the reference (NaN
// with NaN, +inf with +inf, -inf with -inf); anything else at that index is a violation with an
// infinite error. Shapes must be equal, except for leading dimensions of size 1 ([1, C, H, W] and
// [C, H, W] are the same map); a shape mismatch fails without comparing values.
#pragma once
#include <cstdint>
#include <string>

#include "offnet/tensor.hpp"

namespace offnet::check {

struct Tolerance {
    double abs = 1e-5;
    double rel = 1e-4;
    double nmse = 1e-9;
    const char* name = "";    // the entry of core/tolerances.hpp, if it is one
    const char* reason = "";  // why these bounds (printed by validate, and on a failed test)
};

struct Comparison {
    double max_abs = 0, max_rel = 0, nmse = 0;
    // The largest |got - want| / (abs + rel |want|) over the elements: the share of the per-element
    // bound used by the worst element (> 1 is a violation; infinite where the bound is 0).
    double worst_ratio = 0;
    int64_t worst_index = -1, violations = 0, count = 0;
    bool shape_ok = true;
    std::string got_shape, want_shape;
    bool passed(const Tolerance& t) const { return shape_ok && violations == 0 && nmse <= t.nmse; }
    // The share of the tolerance used: max(worst_ratio, nmse / t.nmse); <= 1 where both bounds hold
    // (what a portability report colours its cells by). Infinite for a shape mismatch.
    double margin(const Tolerance& t) const;
    // "n=... max_abs=... max_rel=... nmse=... violations=... worst_index=..." (or the shapes).
    std::string summary() const;
};

// Shapes equal up to leading 1s.
bool same_shape(const Tensor& a, const Tensor& b);

Comparison compare(const Tensor& got, const Tensor& want, const Tolerance& tol);

}  // namespace offnet::check
