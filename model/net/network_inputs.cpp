#include "offnet/error.hpp"
#include "offnet/network.hpp"

namespace offnet {

void check_network_inputs(const Tensor& rgb, const Tensor& sn, int second_channels) {
    const std::string second = second_channels == 3 ? "sn" : "depth";
    require(rgb.rank() == 4 && rgb.shape[0] == 1 && rgb.shape[1] == 3,
            "network input 'rgb' must be 1x3xHxW float32, got " + rgb.shape_str());
    require(sn.rank() == 4 && sn.shape[0] == 1 && sn.shape[1] == second_channels,
            "network input '" + second + "' must be 1x" + std::to_string(second_channels) + "xHxW float32, got " +
                sn.shape_str());
    require(rgb.shape[2] == sn.shape[2] && rgb.shape[3] == sn.shape[3],
            "network inputs rgb " + rgb.shape_str() + " and " + second + " " + sn.shape_str() + " differ");
    const int64_t h = rgb.shape[2], w = rgb.shape[3];
    require(h >= 32 && w >= 32 && h % 32 == 0 && w % 32 == 0,
            "network input size " + std::to_string(w) + "x" + std::to_string(h) +
                " is not a multiple of 32 in both dimensions (OFF-Net downsamples by 32; e.g. 1280x704)");
}

}  // namespace offnet
