// Host tensor shared by the CPU reference and the GPU path: float32, C order, shape as int64 dims.
#pragma once
#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct Tensor {
    std::vector<int64_t> shape;
    std::vector<float> data;

    Tensor() = default;
    explicit Tensor(std::vector<int64_t> shape_, float fill = 0.0f);
    Tensor(std::vector<int64_t> shape_, std::vector<float> data_);

    int64_t numel() const { return static_cast<int64_t>(data.size()); }
    int64_t dim(int i) const;  // negative i counts from the end
    int rank() const { return static_cast<int>(shape.size()); }
    size_t bytes() const { return data.size() * sizeof(float); }
    float* ptr() { return data.data(); }
    const float* ptr() const { return data.data(); }
    // Same data, new shape with the same element count (one dim may be -1).
    Tensor reshaped(std::vector<int64_t> new_shape) const;
    std::string shape_str() const;
};

// Product of the dims; throws Error on a negative dim or more than 2^40 elements (no overflow).
int64_t shape_numel(const std::vector<int64_t>& shape);
// Throws Error "<what> has NaN (or inf) at index [i, j, ...] (flat k)" at the first non-finite value:
// a NaN fed to a network comes out as a plausible-looking constant map (ReLU maps it to 0).
void require_finite(const Tensor& t, const std::string& what);
std::string shape_to_string(const std::vector<int64_t>& shape);

// NumPy .npy I/O: float32, little-endian, C order only; anything else is a clear offnet::Error.
Tensor load_npy(const std::string& path);
void save_npy(const std::string& path, const Tensor& t);

// Deterministic uniform random tensor in [lo, hi) (std::mt19937 seeded by `seed`).
Tensor random_tensor(std::vector<int64_t> shape, uint32_t seed, float lo = -1.0f, float hi = 1.0f);

}  // namespace offnet
OFFNET_PUBLIC_END
