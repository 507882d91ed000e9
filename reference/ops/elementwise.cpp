#include <cmath>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {
namespace {
template <class F>
Tensor unary(const Tensor& a, F f) {
    Tensor y(a.shape);
    for (int64_t i = 0; i < a.numel(); ++i) y.data[i] = f(a.data[i]);
    return y;
}
template <class F>
Tensor binary(const Tensor& a, const Tensor& b, F f, const char* name) {
    require(a.numel() == b.numel(),
            std::string("ref::") + name + ": inputs " + a.shape_str() + " and " + b.shape_str() + " differ in size");
    Tensor y(a.shape);
    for (int64_t i = 0; i < a.numel(); ++i) y.data[i] = f(a.data[i], b.data[i]);
    return y;
}
}  // namespace

Tensor add(const Tensor& a, const Tensor& b) {
    return binary(
        a, b, [](float x, float y) { return x + y; }, "add");
}
Tensor mul(const Tensor& a, const Tensor& b) {
    return binary(
        a, b, [](float x, float y) { return x * y; }, "mul");
}
Tensor sigmoid(const Tensor& a) {
    return unary(a, [](float x) { return static_cast<float>(1.0 / (1.0 + std::exp(-double(x)))); });
}
Tensor gelu(const Tensor& a) {
    return unary(a, [](float x) { return static_cast<float>(0.5 * x * (1.0 + std::erf(double(x) / std::sqrt(2.0)))); });
}
Tensor relu(const Tensor& a) {
    return unary(a, [](float x) { return x > 0.0f ? x : 0.0f; });
}

}  // namespace offnet::ref
