// Every tolerance a device result is held to, named, with its reason: the op tests
// (tests/test_ops*.cpp, tests/test_fp16_storage.cpp), the parity tests and `offnet validate` all
// read them from here, so a bar changes in one place. Figures are abs-or-rel per element, and
// NMSE over the tensor (core/tensor_check.hpp).
#pragma once
#include "core/tensor_check.hpp"

namespace offnet::tolerances {

using check::Tolerance;

// ---- single ops, fp32 storage, against the double-accumulating CPU reference ----
inline constexpr Tolerance kLinear{
    1e-4, 1e-4, 1e-10, "linear",
    "fp32 dot products of K terms of O(1) summed in another order (tiled GPU vs Eigen blocked): typical error "
    "sqrt(K) 2^-24 |y| ~ 1e-6; 1e-4 bounds the worst element, NMSE 1e-10 is ~3 orders above the typical 1e-13"};
inline constexpr Tolerance kGemm{
    2e-4, 2e-4, 1e-10, "gemm",
    "implicit-GEMM conv / long linears: up to ~1-2k fp32 terms of O(1) in another order than the double "
    "reference; the linear bound with longer sums"};
inline constexpr Tolerance kWinograd23{
    2e-4, 2e-4, 1e-10, "winograd23",
    "Winograd F(2x2, 3x3) vs the double direct conv on O(1) random data: the input transform adds 4 values, "
    "G g G^T is rounded once, a GEMM of Cin terms, then A^T M A sums 9 terms with cancellation: a few times the "
    "implicit GEMM's rounding, within its bar (measured on lavapipe: max abs 5.3e-5, NMSE 5.2e-13 at Cin 512)"};
inline constexpr Tolerance kWinograd43{
    1e-3, 1e-3, 1e-10, "winograd43",
    "Winograd F(4x4, 3x3) vs the double direct conv on O(1) random data: the transforms' constants (up to 8 in "
    "A^T, 5 in B^T, 1/24 in G) amplify the rounding 15-40x over F(2x2) (measured on lavapipe: max abs 6.8e-4 on "
    "outputs of O(70) at Cin 512, 2.1e-4 at 128; NMSE <= 1.7e-11)"};
inline constexpr Tolerance kConv2dDirect{1e-4, 1e-4, 1e-10, "conv2d",
                                         "direct conv: sums of Cin/g KH KW <= 576 fp32 terms vs double"};
inline constexpr Tolerance kConvIm2col{1e-4, 1e-4, 1e-11, "conv2d_im2col",
                                       "Eigen float32 GEMM vs double-accumulated loops: K <= 9*96 terms of O(1)"};
inline constexpr Tolerance kLayerNorm{
    2e-5, 1e-4, 1e-10, "layernorm",
    "float one-pass sums over C <= 1031 values vs double: ~1e-6 relative on the normalised value, times gamma in "
    "(-1, 1)"};
inline constexpr Tolerance kExact{0, 0, 0, "exact",
                                  "the same single fp32 operation (add, mul, relu, max) on both sides"};
inline constexpr Tolerance kSigmoid{2e-6, 2e-6, 1e-12, "sigmoid", "the driver's exp() vs double: a few ulps"};
inline constexpr Tolerance kGelu{
    5e-7, 1e-6, 1e-10, "gelu",
    "erf approximation |err| <= 1.5e-7, times 0.5|x| <= 3 for |x| <= 6; NMSE 1e-10 for 1-element cases near 0"};
inline constexpr Tolerance kSoftmax{1e-6, 1e-5, 1e-11, "softmax",
                                    "the driver's exp() vs double, normalised: values in (0, 1]"};
inline constexpr Tolerance kDwconv{1e-5, 1e-5, 1e-11, "dwconv",
                                   "9 fp32 products + bias vs double, then GELU (erf approximation 1.5e-7)"};
inline constexpr Tolerance kResize{1e-6, 1e-5, 1e-12, "resize_bilinear",
                                   "the same float formula on both sides; differences only from fused multiply-adds"};
inline constexpr Tolerance kDecoderHead{
    1e-4, 1e-4, 1e-10, "decoder_head",
    "three bilinear upsamplings (same formula), a sum, ReLU, then a C-term dot per class in another order"};
inline constexpr Tolerance kAttention{
    2e-5, 1e-4, 1e-10, "attention",
    "online softmax (tile-wise rescaling, float exp) vs exact softmax: a convex combination of V rows of O(1)"};

inline constexpr Tolerance kCnnConvLayer{
    1e-4, 1e-4, 1e-9, "cnn_conv_layer",
    "SNE-RoadSeg / FuseNet conv layer as validate runs it: fp32 sums of up to 9 x 512 terms in another order, "
    "BatchNorm folded into the weights (one extra rounding each)"};
inline constexpr Tolerance kCnnConvLayerLong{
    1e-3, 1e-3, 1e-9, "cnn_conv_layer_long",
    "the same with K = 9 Cin > 4608 terms (up to 9 x 2048): the error grows with sqrt(K) and |y|"};

// ---- fp16 storage (inputs rounded to binary16 on both sides, output stored as binary16) ----
inline constexpr Tolerance kFp16Op{
    2e-5, 1e-3, 1e-6, "fp16_op",
    "the output's rounding to binary16: 2^-11 relative if round-to-nearest, a whole half ulp allowed (GLSL leaves "
    "packHalf2x16's rounding open): rel 1e-3; abs 2e-5 for fp32 reordering near 0; NMSE 1e-6 over ~1e-7"};

// ---- the sensor pipeline (spec sections 3, 4) ----
inline constexpr Tolerance kSneNormals{1e-4, 0, 1e-8, "sne_normals",
                                       "the driver's atan/sin/cos vs libm: 1e-4 abs (the spec's bar)"};
inline constexpr Tolerance kRgbResize{1.0 / 255 + 1e-6, 0, 1e-6, "prepare_rgb",
                                      "uint8 resize reproduces OpenCV's fixed point: within one grey level"};
inline constexpr Tolerance kNormalsResize{1e-4, 0, 1e-8, "resize_normals", "float bilinear of normals, as the spec"};

// ---- whole networks ----
inline constexpr Tolerance kTorchRef{
    1e-5, 1e-5, 1e-11, "torch_ref", "CPU reference op vs PyTorch float32 on the same inputs: a few ulps of reordering"};
inline constexpr Tolerance kLogits{1e-3, 1e-3, 1e-8, "logits",
                                   "logits after ~20 layers (OFF-Net): the PyTorch parity bar of the tests"};
inline constexpr Tolerance kCnnLogits{1e-3, 0, 1e-8, "cnn_logits",
                                      "SNE-RoadSeg and FuseNet logits: 1e-3 abs, the PyTorch parity bar of the tests"};
inline constexpr Tolerance kFuseNetLogits{
    2.0, 0, 5e-4, "fusenet_logits",
    "FuseNet's whole network: max-unpooling puts each value where its 2x2 window's maximum was, and windows "
    "holding two values closer than float32 rounding land differently under another summation order, for any "
    "float32 implementation (PyTorch float32 vs float64 at 1280x704: max abs 1.09, NMSE 8.8e-5); the bar is the "
    "full-size parity test's NMSE 5e-4, abs 2 only catches gross errors. Its layers hold the strict conv bars"};
inline constexpr Tolerance kFp16Network{
    3e-2, 3e-2, 5e-5, "fp16_network",
    "fp16 storage through OFF-Net b2: measured logits max abs 3.5e-3, NMSE 1.4e-6 on the 128x96 golden; ~3x (abs) "
    "and ~13x (NMSE) room"};
inline constexpr Tolerance kFp16CnnLogits{
    0.3, 0.3, 3e-3, "fp16_cnn_logits",
    "fp16 storage through SNE-RoadSeg's ~160 layers: the logits bar of its PyTorch parity test "
    "(tests/test_sne_roadseg.cpp, kRoadSegFp16Bar: NMSE 3e-3 is 25 dB); fp16 is a lossy option for it"};

}  // namespace offnet::tolerances
