// CPU reference of shaders/space_to_depth.comp (ref_ops.hpp).
#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor space_to_depth(const Tensor& x, int block, int pad, int blocks_h, int blocks_w) {
    require(x.rank() == 4 && x.dim(0) == 1, "space_to_depth: input must be [1, C, H, W]");
    require(block >= 1 && pad >= 0 && blocks_h >= 1 && blocks_w >= 1, "space_to_depth: bad block map");
    const int64_t c = x.dim(1), h = x.dim(2), w = x.dim(3), width = (int64_t(block) * block * c + 3) / 4 * 4;
    Tensor t({int64_t(blocks_h) * blocks_w, width});
    for (int64_t by = 0; by < blocks_h; ++by)
        for (int64_t bx = 0; bx < blocks_w; ++bx)
            for (int64_t dy = 0; dy < block; ++dy)
                for (int64_t dx = 0; dx < block; ++dx) {
                    const int64_t iy = by * block - pad + dy, ix = bx * block - pad + dx;
                    if (iy < 0 || iy >= h || ix < 0 || ix >= w) continue;
                    for (int64_t ch = 0; ch < c; ++ch)
                        t.data[(by * blocks_w + bx) * width + (dy * block + dx) * c + ch] =
                            x.data[(ch * h + iy) * w + ix];
                }
    return t;
}

}  // namespace offnet::ref
