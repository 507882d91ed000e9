// Shared building block of the CNNs (SNE-RoadSeg, FuseNet): a conv followed by an eval-mode
// BatchNorm, folded into one conv on the host, and the conv weight's device layouts.
#pragma once
#include <string>

#include "offnet/checkpoint.hpp"

namespace offnet::blocks {

struct FoldedConv {
    Tensor weight;  // [Cout, Cin, KH, KW]
    Tensor bias;    // [Cout]
};

// w' = w * gamma / sqrt(var + eps), b' = (b - mean) * gamma / sqrt(var + eps) + beta (b = 0 when
// the conv has no `.bias`), computed in double. `conv` and `bn` are entry prefixes.
FoldedConv fold_conv_batchnorm(const StateDict& state, const std::string& conv, const std::string& bn, float eps);

// Zero-pads a conv weight's output and input channels up to cout x cin (multiples of 4 for the
// vec4 implicit GEMM: a 3-channel image enters as 4 channels, a 2-class output leaves as 4).
Tensor pad_conv_channels(const Tensor& w, int64_t cout, int64_t cin);
Tensor pad_vector(const Tensor& b, int64_t n);

}  // namespace offnet::blocks
