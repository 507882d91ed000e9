// What a run produces from the network's logits (spec section 5): the class map, the class-1
// probability, and the pictures written to disk (probability picture, class mask, demo overlay).
#include <algorithm>
#include <cmath>
#include <cstring>
#include "reference/io/imwrite_checked.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/evaluation.hpp"
#include "reference/eval/image_mat.hpp"

namespace offnet {
namespace {

// The checks of a resize from an h4 x w4 plane of `count` values to out_w x out_h; `fn` and
// `values` ("values", "class values") name them in the message.
void require_plane_resize(const char* fn, size_t count, int w4, int h4, int out_w, int out_h, const char* values) {
    require(w4 > 0 && h4 > 0 && count == static_cast<size_t>(w4) * h4,
            std::string(fn) + ": expected h4 x w4 = " + std::to_string(h4) + " x " + std::to_string(w4) + " " + values +
                ", got " + std::to_string(count));
    require(out_w > 0 && out_h > 0, std::string(fn) + ": output size must be positive");
}

}  // namespace

Prediction prediction_from_logits(const Tensor& logits) {
    require(logits.rank() == 4 && logits.dim(0) == 1 && logits.dim(1) == 2 && logits.dim(2) > 0 && logits.dim(3) > 0,
            "prediction_from_logits: expected logits 1 x 2 x h4 x w4, got " + logits.shape_str());
    Prediction p;
    p.h4 = static_cast<int>(logits.dim(2));
    p.w4 = static_cast<int>(logits.dim(3));
    const size_t plane = static_cast<size_t>(p.h4) * p.w4;
    p.class_map.resize(plane);
    p.probability.resize(plane);
    const float* l0 = logits.ptr();
    const float* l1 = logits.ptr() + plane;
    for (size_t i = 0; i < plane; ++i) {
        require(std::isfinite(l0[i]) && std::isfinite(l1[i]),
                "prediction_from_logits: non-finite logit at pixel " + std::to_string(i));
        p.class_map[i] = l1[i] > l0[i] ? 1 : 0;  // argmax; a tie is class 0 (first maximum)
        // Softmax as PyTorch computes it: shift by the max, exp, normalise (float32).
        const float m = std::max(l0[i], l1[i]);
        const float e0 = std::exp(l0[i] - m), e1 = std::exp(l1[i] - m);
        p.probability[i] = e1 / (e0 + e1);
    }
    return p;
}

ImageU8 probability_picture(const std::vector<float>& probability, int w4, int h4, int out_w, int out_h) {
    require_plane_resize("probability_picture", probability.size(), w4, h4, out_w, out_h, "values");
    float mn = probability[0], mx = probability[0];
    for (float v : probability) {
        require(std::isfinite(v), "probability_picture: non-finite probability");
        mn = std::min(mn, v);
        mx = std::max(mx, v);
    }
    std::vector<uint8_t> q(probability.size(), 0);
    const float range = mx - mn;
    if (range > 0.0f) {  // max == min: all 0 (NumPy's 0/0 would be NaN)
        for (size_t i = 0; i < q.size(); ++i) {
            // float32, NumPy's order: 255 * ((p - min) / (max - min)), then floor.
            const float f = std::floor(255.0f * ((probability[i] - mn) / range));
            q[i] = static_cast<uint8_t>(std::min(255.0f, std::max(0.0f, f)));
        }
    }
    return detail::image_from_mat(detail::resized(detail::view_plane(q, w4, h4), out_w, out_h, cv::INTER_LINEAR));
}

std::vector<float> probability_at_size(const std::vector<float>& probability, int w4, int h4, int out_w, int out_h) {
    require_plane_resize("probability_at_size", probability.size(), w4, h4, out_w, out_h, "values");
    const cv::Mat low(h4, w4, CV_32FC1, const_cast<float*>(probability.data()));
    const cv::Mat full = detail::resized(low, out_w, out_h, cv::INTER_LINEAR);
    std::vector<float> out(static_cast<size_t>(out_w) * out_h);
    for (int y = 0; y < out_h; ++y)
        std::memcpy(out.data() + static_cast<size_t>(y) * out_w, full.ptr<float>(y), sizeof(float) * out_w);
    return out;
}

ImageU8 class_mask_picture(const std::vector<uint8_t>& class_map, int w4, int h4, int out_w, int out_h) {
    require_plane_resize("class_mask_picture", class_map.size(), w4, h4, out_w, out_h, "class values");
    std::vector<uint8_t> m(class_map.size());
    for (size_t i = 0; i < m.size(); ++i) {
        require(class_map[i] <= 1, "class_mask_picture: class values must be 0 or 1");
        m[i] = class_map[i] ? 255 : 0;
    }
    return detail::image_from_mat(detail::resized(detail::view_plane(m, w4, h4), out_w, out_h, cv::INTER_NEAREST));
}

ImageU8 overlay_picture(const ImageU8& rgb, const ImageU8& normals_picture, const ImageU8& mask, float alpha) {
    detail::check_image(rgb, "overlay_picture rgb");
    detail::check_image(normals_picture, "overlay_picture normals picture");
    detail::check_image(mask, "overlay_picture mask");
    require(rgb.channels == 3 && normals_picture.channels == 3,
            "overlay_picture: rgb and normals picture must have 3 channels");
    require(mask.channels == 1, "overlay_picture: mask must have 1 channel");
    require(alpha >= 0.0f && alpha <= 1.0f, "overlay_picture: alpha must be in [0, 1]");
    const int W = rgb.width, H = rgb.height;
    const int pw = std::max(1, W / 2), ph = std::max(1, H / 2);  // demo: 1280x720 -> 640x360

    const cv::Mat rgb_mat = detail::view_mat(rgb);
    const cv::Mat mask_full = detail::resized(detail::view_mat(mask), W, H, cv::INTER_NEAREST);
    cv::Mat painted = rgb_mat.clone();
    const cv::Vec3b green(0, 128, 0);  // RGB order, as the demo's (0, 128, 0)
    for (int y = 0; y < H; ++y) {
        const uint8_t* m = mask_full.ptr<uint8_t>(y);
        cv::Vec3b* px = painted.ptr<cv::Vec3b>(y);
        for (int x = 0; x < W; ++x) {
            if (!m[x]) continue;
            if (alpha >= 1.0f) {
                px[x] = green;
            } else {
                for (int c = 0; c < 3; ++c)
                    px[x][c] = cv::saturate_cast<uint8_t>((1.0f - alpha) * px[x][c] + alpha * green[c]);
            }
        }
    }
    cv::Mat canvas(ph, 3 * pw, CV_8UC3);
    detail::resized(rgb_mat, pw, ph, cv::INTER_LINEAR).copyTo(canvas(cv::Rect(0, 0, pw, ph)));
    detail::resized(detail::view_mat(normals_picture), pw, ph, cv::INTER_LINEAR)
        .copyTo(canvas(cv::Rect(pw, 0, pw, ph)));
    detail::resized(painted, pw, ph, cv::INTER_LINEAR).copyTo(canvas(cv::Rect(2 * pw, 0, pw, ph)));
    return detail::image_from_mat(canvas);
}

void write_image(const std::string& path, const ImageU8& image) {
    detail::check_image(image, "write_image(" + path + ")");
    cv::Mat out;
    if (image.channels == 3)
        cv::cvtColor(detail::view_mat(image), out, cv::COLOR_RGB2BGR);
    else
        out = detail::view_mat(image);
    detail::imwrite_checked(path, out, "image");
}

}  // namespace offnet
