#include "reference/io/rigid_transform.hpp"

#include <cmath>

#include "offnet/error.hpp"

namespace offnet {

void require_rotation(const double* m, size_t stride, const std::string& what) {
    auto r = [&](size_t i, size_t j) { return m[i * stride + j]; };
    for (size_t a = 0; a < 3; ++a)
        for (size_t b = 0; b < 3; ++b) {
            double dot = 0;
            for (size_t k = 0; k < 3; ++k) dot += r(k, a) * r(k, b);
            require(std::abs(dot - (a == b ? 1.0 : 0.0)) <= 1e-3,
                    what + " is not orthonormal (column " + std::to_string(a) + " . column " + std::to_string(b) +
                        " = " + std::to_string(dot) + "): a rigid transform has no scale or shear");
        }
    const double det = r(0, 0) * (r(1, 1) * r(2, 2) - r(1, 2) * r(2, 1)) -
                       r(0, 1) * (r(1, 0) * r(2, 2) - r(1, 2) * r(2, 0)) +
                       r(0, 2) * (r(1, 0) * r(2, 1) - r(1, 1) * r(2, 0));
    require(det > 0, what + " has determinant " + std::to_string(det) + " (a mirror); a rotation has +1");
}

}  // namespace offnet
