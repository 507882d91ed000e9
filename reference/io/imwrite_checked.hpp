// Images out: encoded in memory with cv::imencode (format from the extension), then written with
// write_file_atomic, so a full disk or an interrupt never leaves a partial image under the final
// name (private to model/).
#pragma once
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet::detail {

inline void imwrite_checked(const std::string& path, const cv::Mat& image, const std::string& what) {
    require_image_output(path, what, image.depth() == CV_16U);
    const std::string ext = path.substr(path.find_last_of('.'));
    std::vector<uchar> encoded;
    bool ok = false;
    try {
        ok = cv::imencode(ext, image, encoded);
    } catch (const cv::Exception& e) {
        throw Error(what + " " + path + ": cannot encode (" + e.what() + ")");
    }
    require(ok, what + " " + path + ": cannot encode as " + ext);
    write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()), what);
}

}  // namespace offnet::detail
