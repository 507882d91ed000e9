#include <cmath>
#include <vector>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {
namespace {

struct Taps {
    std::vector<int64_t> i0, i1;
    std::vector<float> l1;  // weight of i1; i0 gets 1 - l1
};

// PyTorch's align_corners=True indices: the ratio in float32 (0 for a single output), then
// s = ratio * o in float32, i0 = floor(s), i1 = min(i0 + 1, n - 1).
Taps taps_for(int64_t n, int64_t out) {
    Taps t;
    const float ratio = out > 1 ? float(n - 1) / float(out - 1) : 0.0f;
    for (int64_t o = 0; o < out; ++o) {
        const float s = ratio * float(o);
        const int64_t i0 = std::min<int64_t>(static_cast<int64_t>(std::floor(s)), n - 1);
        t.i0.push_back(i0);
        t.i1.push_back(std::min<int64_t>(i0 + 1, n - 1));
        t.l1.push_back(s - float(i0));
    }
    return t;
}

}  // namespace

Tensor resize_bilinear_align_corners(const Tensor& x, int out_h, int out_w) {
    require(x.rank() >= 3, "ref::resize_bilinear_align_corners: input must be [.., C, H, W], got " + x.shape_str());
    require(out_h >= 1 && out_w >= 1, "ref::resize_bilinear_align_corners: empty output size");
    const int64_t h = x.dim(-2), w = x.dim(-1), planes = x.numel() / (h * w);
    const Taps ty = taps_for(h, out_h), tx = taps_for(w, out_w);
    std::vector<int64_t> shape = x.shape;
    shape[shape.size() - 2] = out_h;
    shape[shape.size() - 1] = out_w;
    Tensor y(shape);
    for (int64_t pl = 0; pl < planes; ++pl) {
        const float* src = x.ptr() + pl * h * w;
        float* dst = y.ptr() + pl * int64_t(out_h) * out_w;
        for (int oy = 0; oy < out_h; ++oy) {
            const float ly = ty.l1[oy];
            const float* r0 = src + ty.i0[oy] * w;
            const float* r1 = src + ty.i1[oy] * w;
            for (int ox = 0; ox < out_w; ++ox) {
                const float lx = tx.l1[ox];
                const float top = (1.0f - lx) * r0[tx.i0[ox]] + lx * r0[tx.i1[ox]];
                const float bottom = (1.0f - lx) * r1[tx.i0[ox]] + lx * r1[tx.i1[ox]];
                dst[oy * out_w + ox] = (1.0f - ly) * top + ly * bottom;
            }
        }
    }
    return y;
}

}  // namespace offnet::ref
