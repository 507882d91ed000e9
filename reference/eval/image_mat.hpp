// ImageU8 <-> cv::Mat for the eval code (private to model/). The Mat views share or copy bytes;
// no colour conversion happens here (ImageU8 3-channel data stays RGB order inside the Mat).
#pragma once
#include <cstring>
#include <string>

#include <opencv2/core.hpp>

#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"

namespace offnet::detail {

// Checks that the image is non-empty and its byte count matches width*height*channels.
inline void check_image(const ImageU8& im, const std::string& what) {
    require(im.width > 0 && im.height > 0 && (im.channels == 1 || im.channels == 3),
            what + ": expected a non-empty 1- or 3-channel image, got " + std::to_string(im.width) + "x" +
                std::to_string(im.height) + "x" + std::to_string(im.channels));
    require(im.data.size() == static_cast<size_t>(im.width) * im.height * im.channels,
            what + ": pixel buffer size does not match width x height x channels");
}

// A Mat header over the image's bytes (no copy; read only by convention).
inline cv::Mat view_mat(const ImageU8& im) {
    return cv::Mat(im.height, im.width, im.channels == 1 ? CV_8UC1 : CV_8UC3, const_cast<uint8_t*>(im.data.data()));
}

// A Mat header over an h x w uint8 plane.
inline cv::Mat view_plane(const std::vector<uint8_t>& plane, int w, int h) {
    return cv::Mat(h, w, CV_8UC1, const_cast<uint8_t*>(plane.data()));
}

inline ImageU8 image_from_mat(const cv::Mat& m) {
    ImageU8 im;
    im.width = m.cols;
    im.height = m.rows;
    im.channels = m.channels();
    im.data.resize(static_cast<size_t>(m.rows) * m.cols * m.channels());
    const size_t row_bytes = static_cast<size_t>(m.cols) * m.channels();
    for (int y = 0; y < m.rows; ++y) std::memcpy(im.data.data() + y * row_bytes, m.ptr<uint8_t>(y), row_bytes);
    return im;
}

inline std::vector<uint8_t> plane_from_mat(const cv::Mat& m) {
    std::vector<uint8_t> out(static_cast<size_t>(m.rows) * m.cols);
    for (int y = 0; y < m.rows; ++y)
        std::memcpy(out.data() + static_cast<size_t>(y) * m.cols, m.ptr<uint8_t>(y), m.cols);
    return out;
}

// cv::resize of a Mat to w x h (a same-size resize is a copy; OpenCV would do the same).
inline cv::Mat resized(const cv::Mat& m, int w, int h, int interpolation) {
    cv::Mat out;
    cv::resize(m, out, cv::Size(w, h), 0, 0, interpolation);
    return out;
}

}  // namespace offnet::detail
