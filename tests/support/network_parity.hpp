// Shared checks for whole-network parity against PyTorch (tests/test_network.cpp and
// tests/full/test_network_full.cpp).
#pragma once
#include <string>

#include "offnet/network.hpp"
#include "support/compare.hpp"

namespace offnet::test {

// fp16 storage (GpuNetworkOptions::fp16_storage): every stored weight and activation carries a
// binary16 rounding, u = 2^-11 ~ 4.9e-4 relative (the op tests, tests/test_fp16_storage.cpp,
// measure exactly that per op). Over ~20 layers, with layernorms rescaling by 1/std, the
// errors add up: measured on the b2 128x96 golden (tests/test_network.cpp): logits max abs
// 3.5e-3, NMSE 1.4e-6; c1..c4 max abs <= 1.1e-2, NMSE <= 3.9e-6; argmax 100%. The bar keeps ~3x (abs) and ~13x (NMSE)
// over that: abs-or-rel 3e-2, NMSE 5e-5 (an SNR of 43 dB), argmax agreement >= 99% (a pixel whose two logits are within
// the error may flip). fp32 stays the default, held to kNetTol.
inline const Tolerance& kFp16StorageTol = offnet::tolerances::kFp16Network;
inline constexpr double kFp16StorageArgmax = 0.99;

// Fraction of pixels whose argmax class (tie -> class 0) agrees between two 1x2xhxw logit maps.
double argmax_agreement(const Tensor& a, const Tensor& b);

// Loads <dir>/weights.pth, runs the CPU reference and/or the GPU network on <dir>/rgb.npy,
// sn.npy and checks logits (and c1..c4 when present) against PyTorch's within `tol`, argmax
// agreement >= min_agreement. The GPU network is built with `gpu_options` (fp16 storage is held
// to kFp16StorageTol).
void check_network_against_torch(const std::string& dir, bool cpu, bool gpu, const Tolerance& tol, double min_agreement,
                                 const GpuNetworkOptions& gpu_options = {});

}  // namespace offnet::test
