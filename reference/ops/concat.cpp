#include <algorithm>

#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor concat_channels(const std::vector<const Tensor*>& maps) {
    require(!maps.empty(), "ref::concat_channels: nothing to concatenate");
    const int64_t h = maps[0]->dim(-2), w = maps[0]->dim(-1);
    int64_t c = 0;
    for (const Tensor* m : maps) {
        require(m->rank() >= 3 && m->dim(-2) == h && m->dim(-1) == w,
                "ref::concat_channels: maps differ in size (" + maps[0]->shape_str() + " vs " + m->shape_str() + ")");
        c += m->dim(-3);
    }
    Tensor y({1, c, h, w});
    float* dst = y.ptr();
    for (const Tensor* m : maps) dst = std::copy(m->data.begin(), m->data.end(), dst);
    return y;
}

}  // namespace offnet::ref
