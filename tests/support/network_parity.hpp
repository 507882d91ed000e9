// Shared checks for whole-network parity against PyTorch (tests/test_network.cpp and
// tests/full/test_network_full.cpp).
#pragma once
#include <string>

#include "support/compare.hpp"

namespace offnet::test {

// Fraction of pixels whose argmax class (tie -> class 0) agrees between two 1x2xhxw logit maps.
double argmax_agreement(const Tensor& a, const Tensor& b);

// Loads <dir>/weights.pth, runs the CPU reference and/or the GPU network on <dir>/rgb.npy,
// sn.npy and checks logits (and c1..c4 when present) against PyTorch's within `tol`, argmax
// agreement >= min_agreement.
void check_network_against_torch(const std::string& dir, bool cpu, bool gpu, const Tolerance& tol,
                                 double min_agreement);

}  // namespace offnet::test
