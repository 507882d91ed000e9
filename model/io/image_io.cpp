// RGB and 16-bit depth image I/O through OpenCV imgcodecs, converted to cv::Mat-free types.
#include "model/io/imwrite_checked.hpp"
#include <cmath>
#include <cstring>
#include <fstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"

namespace offnet {
namespace {

// imread returns an empty Mat both for a missing file and for an undecodable one; say which.
cv::Mat read_unchanged(const std::string& path, const std::string& what) {
    require_input_file(path, what);
    cv::Mat m;
    try {
        m = cv::imread(path, cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
        throw Error(what + " " + path + ": cannot decode (" + e.what() + ")");
    }
    require(!m.empty(), what + " " + path + ": cannot decode (not a PNG/JPEG image?)");
    return m;
}

std::string depth_name(int depth) {
    switch (depth) {
        case CV_8U: return "8-bit unsigned";
        case CV_8S: return "8-bit signed";
        case CV_16U: return "16-bit unsigned";
        case CV_16S: return "16-bit signed";
        case CV_32F: return "32-bit float";
        default: return "depth code " + std::to_string(depth);
    }
}

}  // namespace

ImageU8 read_rgb(const std::string& path) {
    cv::Mat m = read_unchanged(path, "RGB image");
    require(m.depth() == CV_8U, "RGB image " + path + ": expected 8-bit channels, got " +
                                    depth_name(m.depth()));
    require(m.channels() == 3 || m.channels() == 4,
            "RGB image " + path + ": expected 3 (or 4) channels, got " +
                std::to_string(m.channels()));
    cv::Mat rgb;
    cv::cvtColor(m, rgb, m.channels() == 4 ? cv::COLOR_BGRA2RGB : cv::COLOR_BGR2RGB);
    ImageU8 img;
    img.width = rgb.cols;
    img.height = rgb.rows;
    img.channels = 3;
    img.data.resize(static_cast<size_t>(rgb.rows) * rgb.cols * 3);
    for (int y = 0; y < rgb.rows; ++y)
        std::memcpy(img.data.data() + static_cast<size_t>(y) * rgb.cols * 3, rgb.ptr<uint8_t>(y),
                    static_cast<size_t>(rgb.cols) * 3);
    return img;
}

Tensor read_depth_png(const std::string& path, float scale_divisor) {
    require(std::isfinite(scale_divisor) && scale_divisor > 0,
            "read_depth_png(" + path + "): scale_divisor must be > 0");
    cv::Mat m = read_unchanged(path, "depth PNG");
    require(m.channels() == 1, "depth PNG " + path + ": expected 1 channel, got " +
                                   std::to_string(m.channels()));
    require(m.depth() == CV_16U, "depth PNG " + path + ": expected 16-bit unsigned, got " +
                                     depth_name(m.depth()) +
                                     " (an 8-bit PNG cannot hold depth*256)");
    Tensor t({m.rows, m.cols});
    for (int y = 0; y < m.rows; ++y) {
        const uint16_t* row = m.ptr<uint16_t>(y);
        float* out = t.ptr() + static_cast<size_t>(y) * m.cols;
        // float32 division, as the Python loaders do on a float32 array.
        for (int x = 0; x < m.cols; ++x) out[x] = static_cast<float>(row[x]) / scale_divisor;
    }
    return t;
}

void write_depth_png(const std::string& path, const Tensor& hw_metres, float scale) {
    require(hw_metres.rank() == 2, "write_depth_png(" + path + "): expected an HxW tensor, got " +
                                       hw_metres.shape_str());
    require(std::isfinite(scale) && scale > 0, "write_depth_png(" + path + "): scale must be > 0");
    const int h = static_cast<int>(hw_metres.dim(0)), w = static_cast<int>(hw_metres.dim(1));
    cv::Mat m(h, w, CV_16UC1);
    for (int y = 0; y < h; ++y) {
        uint16_t* row = m.ptr<uint16_t>(y);
        const float* in = hw_metres.ptr() + static_cast<size_t>(y) * w;
        for (int x = 0; x < w; ++x) {
            const double v = std::nearbyint(static_cast<double>(in[x]) * scale);
            row[x] = !(v > 0) ? 0 : v >= 65535.0 ? 65535 : static_cast<uint16_t>(v);
        }
    }
    detail::imwrite_checked(path, m, "depth PNG");
}

}  // namespace offnet
