// RGB and 16-bit depth image I/O through OpenCV imgcodecs, converted to cv::Mat-free types.
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <utility>
#include "reference/io/imwrite_checked.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"

namespace offnet {
namespace {

// Width and height from a PNG's IHDR or a JPEG's SOFn marker, 0x0 for other formats or a header
// too damaged to say (the decoder then reports it).
std::pair<uint64_t, uint64_t> header_size(const std::string& b) {
    auto be = [&](size_t at, int n) {
        uint64_t v = 0;
        for (int i = 0; i < n; ++i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
        return v;
    };
    if (b.size() >= 24 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 && b.compare(12, 4, "IHDR") == 0)
        return {be(16, 4), be(20, 4)};
    if (b.size() >= 4 && static_cast<unsigned char>(b[0]) == 0xFF && static_cast<unsigned char>(b[1]) == 0xD8) {
        size_t i = 2;
        while (i + 9 <= b.size() && static_cast<unsigned char>(b[i]) == 0xFF) {
            const unsigned m = static_cast<unsigned char>(b[i + 1]);
            if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) return {be(i + 7, 2), be(i + 5, 2)};
            i += 2 + be(i + 2, 2);
        }
    }
    return {0, 0};
}

constexpr uint64_t kMaxPixels = uint64_t(1) << 25;  // 32 Mpx: 8x the largest camera the networks take

std::string read_image_bytes(const std::string& path, const std::string& what) {
    require_input_file(path, what);
    std::ifstream f(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    require(!f.bad(), what + " " + path + ": read error");
    require(!bytes.empty(), what + " " + path + ": empty file");
    require(bytes.size() < (size_t(1) << 31), what + " " + path + ": larger than 2 GiB, not a camera image");
    return bytes;
}

// The file's bytes (read once), their size checked from the header before decoding (a few
// hundred bytes of PNG can claim 2^30 pixels, and OpenCV's own limit is read before main() could
// lower it), then decoded from memory. An undecodable file is told apart from a missing one.
cv::Mat decode_unchanged(std::string& bytes, const std::string& path, const std::string& what) {
    const auto [w, h] = header_size(bytes);
    require(w * h <= kMaxPixels, what + " " + path + ": its header says " + std::to_string(w) + "x" +
                                     std::to_string(h) + " pixels, more than the " + std::to_string(kMaxPixels) +
                                     " this tool decodes");
    cv::Mat m;
    try {
        m = cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8U, bytes.data()), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception& e) {
        throw Error(what + " " + path + ": cannot decode (" + e.what() + ")");
    }
    require(!m.empty(), what + " " + path + ": cannot decode (not a PNG/JPEG image?)");
    require(static_cast<uint64_t>(m.total()) <= kMaxPixels, what + " " + path + ": " + std::to_string(m.cols) + "x" +
                                                                std::to_string(m.rows) + " pixels, more than the " +
                                                                std::to_string(kMaxPixels) + " this tool decodes");
    return m;
}

cv::Mat read_unchanged(const std::string& path, const std::string& what) {
    std::string bytes = read_image_bytes(path, what);
    return decode_unchanged(bytes, path, what);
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

std::pair<int, int> image_size(const std::string& path) {
    std::string bytes = read_image_bytes(path, "image");
    const auto [w, h] = header_size(bytes);
    if (w > 0 && h > 0 && w * h <= kMaxPixels) return {static_cast<int>(w), static_cast<int>(h)};
    const cv::Mat m = decode_unchanged(bytes, path, "image");  // another format, or a header to judge
    return {m.cols, m.rows};
}

ImageU8 read_rgb(const std::string& path) {
    cv::Mat m = read_unchanged(path, "RGB image");
    require(m.depth() == CV_8U, "RGB image " + path + ": expected 8-bit channels, got " + depth_name(m.depth()));
    require(m.channels() == 3 || m.channels() == 4,
            "RGB image " + path + ": expected 3 (or 4) channels, got " + std::to_string(m.channels()));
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

ImageU8 read_image_u8(const std::string& path) {
    cv::Mat m = read_unchanged(path, "image");
    if (m.channels() != 1) return read_rgb(path);
    require(m.depth() == CV_8U, "image " + path + ": expected 8-bit channels, got " + depth_name(m.depth()) +
                                    " (a 16-bit depth PNG: read it as depth)");
    ImageU8 img;
    img.width = m.cols;
    img.height = m.rows;
    img.channels = 1;
    img.data.resize(static_cast<size_t>(m.rows) * m.cols);
    for (int y = 0; y < m.rows; ++y)
        std::memcpy(img.data.data() + static_cast<size_t>(y) * m.cols, m.ptr<uint8_t>(y), static_cast<size_t>(m.cols));
    return img;
}

Tensor read_depth_png(const std::string& path, float scale_divisor) {
    require(std::isfinite(scale_divisor) && scale_divisor > 0,
            "read_depth_png(" + path + "): scale_divisor must be > 0");
    cv::Mat m = read_unchanged(path, "depth PNG");
    require(m.channels() == 1, "depth PNG " + path + ": expected 1 channel, got " + std::to_string(m.channels()));
    require(m.depth() == CV_16U, "depth PNG " + path + ": expected 16-bit unsigned, got " + depth_name(m.depth()) +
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
    require(hw_metres.rank() == 2,
            "write_depth_png(" + path + "): expected an HxW tensor, got " + hw_metres.shape_str());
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
