#include "offnet/error.hpp"
#include "offnet/network.hpp"

namespace offnet {

void check_network_inputs(const Tensor& rgb, const Tensor& sn) {
    for (const auto* t : {&rgb, &sn}) {
        const char* name = t == &rgb ? "rgb" : "sn";
        require(t->rank() == 4 && t->shape[0] == 1 && t->shape[1] == 3,
                std::string("network input '") + name + "' must be 1x3xHxW float32, got " + t->shape_str());
    }
    require(rgb.shape == sn.shape, "network inputs rgb " + rgb.shape_str() + " and sn " + sn.shape_str() + " differ");
    const int64_t h = rgb.shape[2], w = rgb.shape[3];
    require(h >= 32 && w >= 32 && h % 32 == 0 && w % 32 == 0,
            "network input size " + std::to_string(w) + "x" + std::to_string(h) +
                " is not a multiple of 32 in both dimensions (OFF-Net downsamples by 32; e.g. 1280x704)");
}

}  // namespace offnet
