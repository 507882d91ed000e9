#include <cmath>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

std::pair<Tensor, Tensor> maxpool2x2_with_offsets(const Tensor& x) {
    require(x.rank() >= 3 && x.dim(-2) >= 2 && x.dim(-1) >= 2, "ref::maxpool2x2_with_offsets: input " + x.shape_str());
    const int64_t c = x.dim(-3), h = x.dim(-2), w = x.dim(-1), oh = h / 2, ow = w / 2;
    Tensor y({1, c, oh, ow}), off({1, c, oh, ow});
    for (int64_t ch = 0; ch < c; ++ch)
        for (int64_t oy = 0; oy < oh; ++oy)
            for (int64_t ox = 0; ox < ow; ++ox) {
                const float* plane = x.ptr() + ch * h * w;
                float best = plane[(2 * oy) * w + 2 * ox];
                int best_k = 0;
                for (int k = 1; k < 4; ++k) {
                    const float v = plane[(2 * oy + k / 2) * w + 2 * ox + k % 2];
                    if (v > best || std::isnan(v)) {
                        best = v;
                        best_k = k;
                    }
                }
                y.data[(ch * oh + oy) * ow + ox] = best;
                off.data[(ch * oh + oy) * ow + ox] = static_cast<float>(best_k);
            }
    return {y, off};
}

Tensor maxunpool2x2(const Tensor& x, const Tensor& offsets, int out_h, int out_w) {
    require(x.rank() >= 3 && offsets.shape == x.shape, "ref::maxunpool2x2: offsets must match the pooled map");
    const int64_t c = x.dim(-3), h = x.dim(-2), w = x.dim(-1);
    require(out_h >= 2 * h && out_h <= 2 * h + 1 && out_w >= 2 * w && out_w <= 2 * w + 1,
            "ref::maxunpool2x2: output size must be 2h (or 2h + 1)");
    Tensor y({1, c, out_h, out_w});
    for (int64_t ch = 0; ch < c; ++ch)
        for (int64_t py = 0; py < h; ++py)
            for (int64_t px = 0; px < w; ++px) {
                const int k = static_cast<int>(offsets.data[(ch * h + py) * w + px]);
                y.data[(ch * out_h + 2 * py + k / 2) * out_w + 2 * px + k % 2] = x.data[(ch * h + py) * w + px];
            }
    return y;
}

}  // namespace offnet::ref
