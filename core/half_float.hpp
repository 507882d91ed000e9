// IEEE 754 binary16 <-> float32 on the host, for fp16-stored device tensors (upload, download)
// and for the tests' references (rounding a tensor to what fp16 storage keeps).
#pragma once
#include <cstdint>

#include "offnet/tensor.hpp"

namespace offnet::gpu {

// Round to nearest, ties to even; overflow gives +-inf, NaN stays NaN, subnormals are kept.
uint16_t float_to_half(float f);
float half_to_float(uint16_t h);
// Every value of `t` rounded to binary16 and back.
Tensor round_to_half(const Tensor& t);

}  // namespace offnet::gpu
