// Source positions and weights of OpenCV 4.x cv::resize(INTER_LINEAR) along one axis
// (imgproc/resize.cpp): f = (float)((d + 0.5) * scale - 0.5) with scale = 1 / (dst / src) in
// double, s = floor(f), f -= s. Columns (`clamp_weights`): s < 0 -> s = 0, f = 0; s >= src - 1 ->
// s = src - 1, f = 0. Rows: the weights keep f and only the indices are clamped to the image.
// Shared by the uint8 table (prepare_rgb: weights in 11-bit fixed point) and the float table
// (resize_normals).
#pragma once
#include <vector>

namespace offnet::gpu {

struct LinearTap {
    int s0, s1;    // source indices
    float w0, w1;  // their weights, 1 - f and f
};

std::vector<LinearTap> opencv_linear_taps(int src, int dst, bool clamp_weights);

}  // namespace offnet::gpu
