// A validate row from the library's one comparison (core/tensor_check.hpp) under a named
// tolerance of core/tolerances.hpp: what every validate table (OFF-Net, SNE-RoadSeg,
// FuseNet, the sensor pipeline) is made of.
#pragma once
#include <string>

#include "core/tensor_check.hpp"
#include "core/tolerances.hpp"
#include "offnet/validation.hpp"

namespace offnet {

ValidationRow validation_row(const std::string& name, const Tensor& got, const Tensor& want,
                             const check::Tolerance& tol);

}  // namespace offnet
