#include "host/ops/opencv_linear_taps.hpp"

#include <algorithm>
#include <cmath>

#include "offnet/error.hpp"

namespace offnet::gpu {

std::vector<LinearTap> opencv_linear_taps(int src, int dst, bool clamp_weights) {
    require(src > 0 && dst > 0, "opencv_linear_taps: sizes must be positive");
    std::vector<LinearTap> taps(static_cast<size_t>(dst));
    const double scale = 1.0 / (static_cast<double>(dst) / src);
    for (int d = 0; d < dst; ++d) {
        float f = static_cast<float>((d + 0.5) * scale - 0.5);
        int s = static_cast<int>(std::floor(f));
        f -= static_cast<float>(s);
        if (clamp_weights) {
            if (s < 0) f = 0, s = 0;
            if (s >= src - 1) f = 0, s = src - 1;
            taps[d] = {s, std::min(s + 1, src - 1), 1.0f - f, f};
        } else {
            taps[d] = {std::clamp(s, 0, src - 1), std::clamp(s + 1, 0, src - 1), 1.0f - f, f};
        }
    }
    return taps;
}

}  // namespace offnet::gpu
