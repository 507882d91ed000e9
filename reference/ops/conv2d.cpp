#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor conv2d(const Tensor& x, const Tensor& w, const Tensor* bias, const Conv2dOptions& o) {
    require(x.rank() == 3 || (x.rank() == 4 && x.shape[0] == 1),
            "ref::conv2d: input must be [1,C,H,W], got " + x.shape_str());
    require(w.rank() == 4, "ref::conv2d: weight must be [Cout,Cin/g,KH,KW]");
    const int64_t cin = x.dim(-3), h = x.dim(-2), wd = x.dim(-1);
    const int64_t cout = w.shape[0], cin_g = w.shape[1], kh = w.shape[2], kw = w.shape[3];
    require(o.groups >= 1 && cin % o.groups == 0 && cout % o.groups == 0 && cin_g == cin / o.groups,
            "ref::conv2d: channel/group mismatch for weight " + w.shape_str());
    const int64_t oh = (h + 2 * o.pad_y - kh) / o.stride_y + 1, ow = (wd + 2 * o.pad_x - kw) / o.stride_x + 1;
    require(oh >= 1 && ow >= 1, "ref::conv2d: input smaller than the kernel");
    Tensor y({1, cout, oh, ow});
    const int64_t cout_g = cout / o.groups;
    for (int64_t co = 0; co < cout; ++co) {
        const int64_t g = co / cout_g;
        for (int64_t oy = 0; oy < oh; ++oy)
            for (int64_t ox = 0; ox < ow; ++ox) {
                double acc = bias ? bias->data[co] : 0.0;
                for (int64_t ci = 0; ci < cin_g; ++ci)
                    for (int64_t ky = 0; ky < kh; ++ky) {
                        int64_t iy = oy * o.stride_y + ky - o.pad_y;
                        if (iy < 0 || iy >= h) continue;
                        for (int64_t kx = 0; kx < kw; ++kx) {
                            int64_t ix = ox * o.stride_x + kx - o.pad_x;
                            if (ix < 0 || ix >= wd) continue;
                            acc += double(x.data[((g * cin_g + ci) * h + iy) * wd + ix]) *
                                   w.data[((co * cin_g + ci) * kh + ky) * kw + kx];
                        }
                    }
                y.data[(co * oh + oy) * ow + ox] = static_cast<float>(acc);
            }
    }
    return y;
}

}  // namespace offnet::ref
