#include <algorithm>
#include <limits>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor maxpool2d(const Tensor& x, int kernel, int stride, int pad) {
    require(x.rank() >= 3, "ref::maxpool2d: input must be [1,C,H,W], got " + x.shape_str());
    require(kernel >= 1 && stride >= 1 && pad >= 0 && 2 * pad <= kernel, "ref::maxpool2d: bad kernel/stride/pad");
    const int64_t c = x.dim(-3), h = x.dim(-2), w = x.dim(-1);
    const int64_t oh = (h + 2 * pad - kernel) / stride + 1, ow = (w + 2 * pad - kernel) / stride + 1;
    require(oh >= 1 && ow >= 1, "ref::maxpool2d: input smaller than the kernel");
    Tensor y({1, c, oh, ow});
    for (int64_t ch = 0; ch < c; ++ch)
        for (int64_t oy = 0; oy < oh; ++oy)
            for (int64_t ox = 0; ox < ow; ++ox) {
                float best = -std::numeric_limits<float>::infinity();
                for (int64_t ky = 0; ky < kernel; ++ky) {
                    const int64_t iy = oy * stride - pad + ky;
                    if (iy < 0 || iy >= h) continue;
                    for (int64_t kx = 0; kx < kernel; ++kx) {
                        const int64_t ix = ox * stride - pad + kx;
                        if (ix >= 0 && ix < w) best = std::max(best, x.data[(ch * h + iy) * w + ix]);
                    }
                }
                y.data[(ch * oh + oy) * ow + ox] = best;
            }
    return y;
}

}  // namespace offnet::ref
