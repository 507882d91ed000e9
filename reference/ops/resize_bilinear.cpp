#include <algorithm>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

// PyTorch upsample_bilinear2d with align_corners = False: source coordinate
// (dst + 0.5) * in/out - 0.5, clamped below at 0; the upper neighbour is clamped to the edge.
Tensor resize_bilinear(const Tensor& x, int out_h, int out_w) {
    require(x.rank() >= 3, "ref::resize_bilinear: input must be [..., C, H, W]");
    require(out_h > 0 && out_w > 0, "ref::resize_bilinear: empty output size");
    const int64_t h = x.dim(-2), w = x.dim(-1);
    const int64_t planes = x.numel() / (h * w);
    std::vector<int64_t> shape = x.shape;
    shape[shape.size() - 2] = out_h;
    shape[shape.size() - 1] = out_w;
    Tensor y(shape);
    const float sh = float(h) / float(out_h), sw = float(w) / float(out_w);
    for (int64_t p = 0; p < planes; ++p)
        for (int oy = 0; oy < out_h; ++oy) {
            float sy = std::max((oy + 0.5f) * sh - 0.5f, 0.0f);
            int64_t y0 = std::min<int64_t>(static_cast<int64_t>(sy), h - 1), y1 = std::min<int64_t>(y0 + 1, h - 1);
            float ly = sy - float(y0);
            for (int ox = 0; ox < out_w; ++ox) {
                float sx = std::max((ox + 0.5f) * sw - 0.5f, 0.0f);
                int64_t x0 = std::min<int64_t>(static_cast<int64_t>(sx), w - 1), x1 = std::min<int64_t>(x0 + 1, w - 1);
                float lx = sx - float(x0);
                const float* in = x.ptr() + p * h * w;
                float v = (1 - ly) * ((1 - lx) * in[y0 * w + x0] + lx * in[y0 * w + x1]) +
                          ly * ((1 - lx) * in[y1 * w + x0] + lx * in[y1 * w + x1]);
                y.data[(p * out_h + oy) * out_w + ox] = v;
            }
        }
    return y;
}

}  // namespace offnet::ref
