// Evaluation and prediction outputs (spec section 5): the published ORFD test protocol (confusion
// matrix over a split, five metrics for class 1 = traversable), a full-resolution variant, and
// the pictures a run writes (class mask, probability picture, demo-style overlay).
// No OpenCV types in this header. Images are offnet::ImageU8 (HWC; 3 channels are RGB order,
// 1 channel is grey). Every bad input is an offnet::Error naming what was expected.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// ---------------------------------------------------------------- metrics

// 2x2 confusion matrix, rows = ground truth, columns = prediction:
//   [[tn, fp],
//    [fn, tp]]      (class 1 = traversable is the positive class)
struct Confusion {
    uint64_t tn = 0, fp = 0, fn = 0, tp = 0;
    uint64_t total() const { return tn + fp + fn + tp; }
    Confusion& operator+=(const Confusion& o);  // an Error where a count would pass 2^64
};
Confusion operator+(Confusion a, const Confusion& b);
bool operator==(const Confusion& a, const Confusion& b);
inline bool operator!=(const Confusion& a, const Confusion& b) { return !(a == b); }
// "[[tn, fp], [fn, tp]]"
std::string to_string(const Confusion& c);

// For class 1, as the published test.py (spec section 5):
//   accuracy  = (TP + TN) / all           precision = TP / (TP + FP)
//   recall    = TP / (TP + FN)            f_score   = 2 P R / (P + R)
//   iou       = TP / (TP + FP + FN)
// Zero denominators: the published code returns all zeros for an empty matrix and otherwise lets
// NumPy produce NaN for 0/0 (e.g. precision when nothing is predicted traversable). Here every
// ratio whose denominator is 0 is 0 instead (its numerator is then 0 as well), so a split with
// no positives reports 0 rather than NaN and sums/averages stay finite. scripts/golden/orfd_metrics.py
// applies the same rule.
struct Metrics {
    double accuracy = 0, precision = 0, recall = 0, f_score = 0, iou = 0;
};
Metrics compute_metrics(const Confusion& c);

// ---------------------------------------------------------------- ground truth and scoring

// gt_image/<ts>_fillcolor.png read with read_rgb (RGB order): label 1 where blue (channel 2) > 200,
// else 0 (white = traversable -> 1; grey "unreachable" and black -> 0). Row-major H x W.
std::vector<uint8_t> label_from_gt(const ImageU8& gt);

enum class Protocol {
    // Published test.py (the paper's table): the label is resized to the prediction's size
    // (W/4 x H/4 of the network size, e.g. 320x176 for 1280x704) with INTER_NEAREST, as the
    // training loader does; then label and prediction are both resized to the original size (the
    // ground-truth image's size, e.g. 1280x720) with INTER_NEAREST; all pixels are counted.
    Official,
    // Prediction resized to the label's full resolution with INTER_NEAREST and compared with the
    // full-resolution label (no detour of the label through W/4 x H/4).
    Full,
};
const char* protocol_name(Protocol p);  // "official" / "full"

// pred_class: h4 x w4 row-major, each 0 or 1 (anything else is an Error). gt: the fillcolor image
// as read_rgb returns it (3 channels). All resizing is OpenCV cv::resize INTER_NEAREST.
Confusion score_frame(const std::vector<uint8_t>& pred_class, int w4, int h4, const ImageU8& gt, Protocol protocol);

// ---------------------------------------------------------------- prediction outputs

// From logits 1 x 2 x h4 x w4 (the network output).
struct Prediction {
    int w4 = 0, h4 = 0;
    std::vector<uint8_t> class_map;  // argmax over the 2 logits, a tie is class 0; 0/1
    std::vector<float> probability;  // softmax(logits)[1], float32
};
Prediction prediction_from_logits(const Tensor& logits);

// Probability picture (spec section 5): per image q = floor(255 * ((p - min) / (max - min))) in
// float32 as NumPy evaluates it; when max == min (a constant map, where NumPy's 0/0 gives NaN)
// the picture is all 0. Then the uint8 picture is resized to out_w x out_h with INTER_LINEAR.
// Returns a 1-channel image.
ImageU8 probability_picture(const std::vector<float>& probability, int w4, int h4, int out_w, int out_h);

// The class-1 probability at out_w x out_h (the image's size, where the class mask is), float32,
// resized with cv::resize INTER_LINEAR (half-pixel centres, edges clamped) from h4 x w4.
std::vector<float> probability_at_size(const std::vector<float>& probability, int w4, int h4, int out_w, int out_h);

// Class mask at the original size: 255 = traversable, 0 = not; resized with INTER_NEAREST (a
// mask must stay two-valued, and that is how the protocol resizes predictions). 1 channel.
ImageU8 class_mask_picture(const std::vector<uint8_t>& class_map, int w4, int h4, int out_w, int out_h);

// The published demo's picture (data/orfd-examples/y0613_1242/official_demo_output.png):
// three panels side by side, [RGB | normals picture | RGB with freespace painted green], each
// panel the original image scaled to half its size (1280x720 -> 640x360 panels, 1920x360 in all)
// with INTER_LINEAR. The freespace is painted at the original size, before scaling, in
// RGB (0, 128, 0) at full opacity as the demo does (alpha < 1 blends instead).
// The demo's RGB panels have red and blue swapped (the published code imwrite()s an RGB array as
// if it were BGR); this picture keeps true colours. Its normals panel matches the demo's (mean
// |diff| 0.15 of 255 on the bundled frame, tests/test_geometric.cpp).
// rgb: original RGB image; normals_picture: normals_to_rgb_image of the full-resolution SNE
// normals (any size, scaled to the panel); mask: 1-channel, nonzero = traversable, any size
// (resized to the RGB's size with INTER_NEAREST), e.g. class_mask_picture's output.
ImageU8 overlay_picture(const ImageU8& rgb, const ImageU8& normals_picture, const ImageU8& mask, float alpha = 1.0f);

// Writes a 1- or 3-channel (RGB, stored as BGR) ImageU8 with cv::imwrite (format from the
// file extension). Errors name the path.
void write_image(const std::string& path, const ImageU8& image);

}  // namespace offnet
OFFNET_PUBLIC_END
