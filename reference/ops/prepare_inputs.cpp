// Network input preparation (spec section 1): RGB and surface normals resized to the network
// size with OpenCV INTER_LINEAR, plus the normals picture used for inspection.
#include <cmath>
#include <cstring>
#include "reference/io/imwrite_checked.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet {
namespace {

// Spec section 1: the network needs H and W divisible by 32 (its coarsest stage is 1/32);
// anything else is refused rather than silently padded.
void check_network_size(int width, int height, const char* who) {
    require(width > 0 && height > 0 && width % 32 == 0 && height % 32 == 0,
            std::string(who) + ": network size must be positive multiples of 32, got " + std::to_string(width) + "x" +
                std::to_string(height));
}

}  // namespace

Tensor prepare_rgb(const ImageU8& rgb, int width, int height) {
    check_network_size(width, height, "prepare_rgb");
    require(rgb.channels == 3 && rgb.width > 0 && rgb.height > 0 &&
                rgb.data.size() == static_cast<size_t>(rgb.width) * rgb.height * 3,
            "prepare_rgb: expected a non-empty 3-channel HWC image with width*height*3 bytes");
    const cv::Mat src(rgb.height, rgb.width, CV_8UC3, const_cast<uint8_t*>(rgb.data.data()));
    cv::Mat dst;
    // Resize the uint8 image (not float): OpenCV's 8-bit path rounds its fixed-point result to
    // uint8, which the published loader's numbers include.
    cv::resize(src, dst, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    Tensor out({1, 3, height, width});
    const size_t plane = static_cast<size_t>(height) * width;
    for (int y = 0; y < height; ++y) {
        const uint8_t* row = dst.ptr<uint8_t>(y);
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < 3; ++c)
                out.data[c * plane + static_cast<size_t>(y) * width + x] = static_cast<float>(row[3 * x + c]) / 255.0f;
    }
    return out;
}

Tensor resize_normals(const Tensor& normals, int width, int height) {
    check_network_size(width, height, "resize_normals");
    const bool ok = (normals.rank() == 3 && normals.dim(0) == 3) ||
                    (normals.rank() == 4 && normals.dim(0) == 1 && normals.dim(1) == 3);
    require(ok && normals.numel() > 0, "resize_normals: expected 3xHxW or 1x3xHxW normals, got " + normals.shape_str());
    const int h = static_cast<int>(normals.dim(-2)), w = static_cast<int>(normals.dim(-1));
    const size_t plane = static_cast<size_t>(h) * w;
    cv::Mat src(h, w, CV_32FC3);  // HWC for one cv::resize call over all three channels
    for (int y = 0; y < h; ++y) {
        float* row = src.ptr<float>(y);
        for (int x = 0; x < w; ++x)
            for (int c = 0; c < 3; ++c) row[3 * x + c] = normals.data[c * plane + static_cast<size_t>(y) * w + x];
    }
    cv::Mat dst;
    cv::resize(src, dst, cv::Size(width, height), 0, 0, cv::INTER_LINEAR);
    Tensor out({1, 3, height, width});
    const size_t oplane = static_cast<size_t>(height) * width;
    for (int y = 0; y < height; ++y) {
        const float* row = dst.ptr<float>(y);
        for (int x = 0; x < width; ++x)
            for (int c = 0; c < 3; ++c) out.data[c * oplane + static_cast<size_t>(y) * width + x] = row[3 * x + c];
    }
    return out;
}

ImageU8 normals_to_rgb_image(const Tensor& normals) {
    const bool ok = (normals.rank() == 3 && normals.dim(0) == 3) ||
                    (normals.rank() == 4 && normals.dim(0) == 1 && normals.dim(1) == 3);
    require(ok && normals.numel() > 0,
            "normals_to_rgb_image: expected 3xHxW or 1x3xHxW normals, got " + normals.shape_str());
    ImageU8 img;
    img.height = static_cast<int>(normals.dim(-2));
    img.width = static_cast<int>(normals.dim(-1));
    img.channels = 3;
    const size_t plane = static_cast<size_t>(img.height) * img.width;
    img.data.resize(plane * 3);
    for (size_t p = 0; p < plane; ++p)
        for (int c = 0; c < 3; ++c) {
            const float n = normals.data[c * plane + p];
            const float v = std::nearbyint((n + 1.0f) / 2.0f * 255.0f);
            img.data[3 * p + c] = !(v > 0.0f) ? 0 : v >= 255.0f ? 255 : static_cast<uint8_t>(v);
        }
    return img;
}

void write_rgb_png(const std::string& path, const ImageU8& image) {
    require(image.channels == 3 && image.width > 0 && image.height > 0 &&
                image.data.size() == static_cast<size_t>(image.width) * image.height * 3,
            "write_rgb_png(" + path + "): expected a non-empty 3-channel image");
    const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.data.data()));
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    detail::imwrite_checked(path, bgr, "PNG");
}

}  // namespace offnet
