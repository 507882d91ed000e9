// cv::imwrite with OpenCV exceptions and a false return both turned into an offnet::Error that
// names the file (private to model/).
#pragma once
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "offnet/error.hpp"

namespace offnet::detail {

inline void imwrite_checked(const std::string& path, const cv::Mat& image, const std::string& what) {
    bool ok = false;
    try {
        ok = cv::imwrite(path, image);
    } catch (const cv::Exception& e) {
        throw Error(what + " " + path + ": cannot write (" + e.what() + ")");
    }
    require(ok, what + " " + path + ": cannot write (directory missing or unknown extension?)");
}

}  // namespace offnet::detail
