// Confusion matrices, the five class-1 metrics, ground-truth labels and per-frame scoring under
// the published protocol and the full-resolution one (spec section 5).
#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/evaluation.hpp"
#include "reference/eval/image_mat.hpp"

namespace offnet {

// Exact or refused: a sum past 64 bits (of a count, or of the four, which total() adds) is an
// Error, never a count that wrapped around.
Confusion& Confusion::operator+=(const Confusion& o) {
    Confusion sum;
    uint64_t all = 0;
    const bool wrapped = __builtin_add_overflow(tn, o.tn, &sum.tn) || __builtin_add_overflow(fp, o.fp, &sum.fp) ||
                         __builtin_add_overflow(fn, o.fn, &sum.fn) || __builtin_add_overflow(tp, o.tp, &sum.tp) ||
                         __builtin_add_overflow(sum.tn, sum.fp, &all) || __builtin_add_overflow(all, sum.fn, &all) ||
                         __builtin_add_overflow(all, sum.tp, &all);
    if (wrapped)
        throw Error("confusion matrix " + to_string(*this) + " + " + to_string(o) +
                    ": the pixel counts pass 2^64 (more frames than any split has, or a forged report)");
    *this = sum;
    return *this;
}

Confusion operator+(Confusion a, const Confusion& b) { return a += b; }

bool operator==(const Confusion& a, const Confusion& b) {
    return a.tn == b.tn && a.fp == b.fp && a.fn == b.fn && a.tp == b.tp;
}

std::string to_string(const Confusion& c) {
    return "[[" + std::to_string(c.tn) + ", " + std::to_string(c.fp) + "], [" + std::to_string(c.fn) + ", " +
           std::to_string(c.tp) + "]]";
}

namespace {
// n / d, and 0 where d == 0 (see evaluation.hpp: NumPy would give NaN for 0/0).
double ratio(double n, double d) { return d == 0.0 ? 0.0 : n / d; }
}  // namespace

Metrics compute_metrics(const Confusion& c) {
    const double tn = static_cast<double>(c.tn), fp = static_cast<double>(c.fp);
    const double fn = static_cast<double>(c.fn), tp = static_cast<double>(c.tp);
    Metrics m;
    m.accuracy = ratio(tp + tn, tn + fp + fn + tp);
    m.precision = ratio(tp, tp + fp);
    m.recall = ratio(tp, tp + fn);
    // The published order of operations: 2 * (recall * pre) / (recall + pre).
    m.f_score = ratio(2.0 * (m.recall * m.precision), m.recall + m.precision);
    m.iou = ratio(tp, tp + fp + fn);
    return m;
}

std::vector<uint8_t> label_from_gt(const ImageU8& gt) {
    detail::check_image(gt, "label_from_gt");
    require(gt.channels == 3, "label_from_gt: expected a 3-channel (RGB) fillcolor image, got " +
                                  std::to_string(gt.channels) + " channel(s)");
    const size_t n = static_cast<size_t>(gt.width) * gt.height;
    std::vector<uint8_t> label(n);
    for (size_t i = 0; i < n; ++i) label[i] = gt.data[3 * i + 2] > 200 ? 1 : 0;  // blue, RGB order
    return label;
}

const char* protocol_name(Protocol p) { return p == Protocol::Official ? "official" : "full"; }

namespace {

// Counts label/prediction pairs (both 0/1, same size), like the published fast_hist bincount.
Confusion count(const cv::Mat& label, const cv::Mat& pred) {
    Confusion c;
    for (int y = 0; y < label.rows; ++y) {
        const uint8_t* l = label.ptr<uint8_t>(y);
        const uint8_t* p = pred.ptr<uint8_t>(y);
        for (int x = 0; x < label.cols; ++x) {
            const int k = 2 * l[x] + p[x];
            if (k == 0)
                ++c.tn;
            else if (k == 1)
                ++c.fp;
            else if (k == 2)
                ++c.fn;
            else
                ++c.tp;
        }
    }
    return c;
}

}  // namespace

Confusion score_frame(const std::vector<uint8_t>& pred_class, int w4, int h4, const ImageU8& gt, Protocol protocol) {
    require(w4 > 0 && h4 > 0 && pred_class.size() == static_cast<size_t>(w4) * h4,
            "score_frame: prediction must hold h4 x w4 = " + std::to_string(h4) + " x " + std::to_string(w4) +
                " class values, got " + std::to_string(pred_class.size()));
    for (uint8_t v : pred_class)
        require(v <= 1, "score_frame: prediction class values must be 0 or 1, got " + std::to_string(v));
    const std::vector<uint8_t> label = label_from_gt(gt);
    const int W = gt.width, H = gt.height;
    const cv::Mat label_full = detail::view_plane(label, W, H);
    const cv::Mat pred = detail::view_plane(pred_class, w4, h4);
    const cv::Mat pred_full = detail::resized(pred, W, H, cv::INTER_NEAREST);
    if (protocol == Protocol::Full) return count(label_full, pred_full);
    // Official: the label takes the training loader's detour through the prediction's size.
    const cv::Mat label_small = detail::resized(label_full, w4, h4, cv::INTER_NEAREST);
    return count(detail::resized(label_small, W, H, cv::INTER_NEAREST), pred_full);
}

}  // namespace offnet
