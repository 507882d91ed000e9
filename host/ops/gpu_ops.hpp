// GPU op dispatchers: each records one op into a CommandSequence. One op per source file
// (host/ops/<op>.cpp), matching shaders/<op>.comp and the CPU reference reference/ops/<op>.cpp.
// Shapes are checked here; a size an op cannot take is an offnet::Error naming the op.
#pragma once
#include "host/gpu_tensor.hpp"
#include "offnet/error.hpp"

namespace offnet::gpu {

// y[M,N] = x[M,K] wt[K,N] (+ bias[N]) (+ residual[M,N]) (ReLU if relu). M = x.numel / K.
// wt is nn.Linear's weight TRANSPOSED (K x N): linear_weight_layout makes it.
Tensor linear_weight_layout(const Tensor& weight);  // [N, K] (PyTorch) -> [K, N]
void linear(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& wt, const GpuTensor* bias,
            const GpuTensor* residual, const GpuTensor& y, bool relu = false);

// Per-row layernorm over the last dimension of x.
void layernorm(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& gamma, const GpuTensor& beta, float eps,
               const GpuTensor& y);

enum class Elementwise : uint32_t { Add = 0, Mul = 1, Sigmoid = 2, Gelu = 3, Relu = 4 };
// y = op(a, b) element by element (b ignored, may be null, for unary ops). Tensors larger than
// the device's storage-buffer range are processed in chunks.
void elementwise(vk::CommandSequence& seq, Elementwise op, const GpuTensor& a, const GpuTensor* b, const GpuTensor& y);

// Softmax over the last dimension.
void softmax(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& y);

struct Conv2dShape {
    int cin = 0, in_h = 0, in_w = 0, cout = 0;
    int kernel_h = 1, kernel_w = 1, stride_y = 1, stride_x = 1, pad_y = 0, pad_x = 0, groups = 1;
    bool input_hwc = false, output_hwc = false, gelu = false;
    int out_h() const { return (in_h + 2 * pad_y - kernel_h) / stride_y + 1; }
    int out_w() const { return (in_w + 2 * pad_x - kernel_w) / stride_x + 1; }
};
// x: [Cin,H,W] or tokens [H*W,Cin]; w: [Cout,Cin/groups,KH,KW]; y: [Cout,OH,OW] or [OH*OW,Cout].
void conv2d(vk::CommandSequence& seq, const Conv2dShape& shape, const GpuTensor& x, const GpuTensor& w,
            const GpuTensor* bias, const GpuTensor& y);

// Channel views of token maps for the implicit-GEMM convs: pixels `in_stride` channels apart
// with the input's channel 0 at `in_offset` (0, 0 = dense), the same for the output; all
// multiples of 4. SNE-RoadSeg's concats are such views of one wide buffer (no copies).
struct ConvViews {
    int in_stride = 0, in_offset = 0, out_stride = 0, out_offset = 0;
};
// The input and output channel strides of `views` (0 = dense: Cin, Cout), checked against the
// shape: multiples of 4, channels within the stride. `op` names the op in the errors.
struct ConvStrides {
    int in, out;
};
ConvStrides conv_view_strides(const std::string& op, const Conv2dShape& shape, const ConvViews& views);
// After bias: + residual (same shape as the output, dense), ReLU, then + post_add (dense), then
// halved if post_mean (FuseNet's (y + x) / 2 fusion).
struct ConvEpilogue {
    const GpuTensor* residual = nullptr;
    bool relu = false;
    const GpuTensor* post_add = nullptr;
    bool post_mean = false;
};

// Implicit-GEMM conv2d for token-layout input and output (groups 1, Cin, Cout % 4 == 0, equal
// strides/paddings): much faster than conv2d on texel-friendly devices. w_gemm is
// conv2d_gemm_weight_layout(w): [(ky, kx, ci), Cout]. Outputs larger than one storage binding
// are written in row chunks. The weight layout is also that of conv2d_upsample2 and conv2d_unpool2.
bool conv2d_gemm_supported(const Conv2dShape& shape);
// [Cout, Cin, KH, KW] (PyTorch) -> [(ky, kx, ci), Cout].
Tensor conv2d_gemm_weight_layout(const Tensor& weight);
void conv2d_gemm(vk::CommandSequence& seq, const Conv2dShape& shape, const GpuTensor& x, const GpuTensor& w_gemm,
                 const GpuTensor& bias, const GpuTensor& y, const ConvViews& views = {},
                 const ConvEpilogue& epilogue = {});

// conv2d_gemm of the input upsampled x2 (bilinear, align_corners = True) without storing the
// upsampled map: shape.in_h / in_w are the STORED input's size, the conv sees 2 in_h x 2 in_w.
void conv2d_upsample2(vk::CommandSequence& seq, const Conv2dShape& shape, const GpuTensor& x, const GpuTensor& w_gemm,
                      const GpuTensor& bias, const GpuTensor& y, const ConvViews& views = {},
                      const ConvEpilogue& epilogue = {});

// Winograd F(m x m, 3x3) form of conv2d_gemm (m = 2 or 4) for 3x3, stride 1, padding 1
// (host/ops/conv2d_winograd.cpp): the same views and epilogue. The weight is
// conv2d_winograd_weight_layout(w, m), uploaded once: (m + 2)^2 matrices [Cin, Cout] (position
// k = i (m + 2) + j of G w G^T); m follows from their number. The transformed tiles and the
// GEMMs' products of one chunk of tile rows live in two float32 scratch buffers, each of at least
// winograd_scratch_floats(shape, m, budget) floats (whole tile rows within `budget_bytes`, at
// least one).
bool conv2d_winograd_supported(const Conv2dShape& shape);
std::vector<Tensor> conv2d_winograd_weight_layout(const Tensor& weight, int out_tile);
// That layout of `weight` ([Cout, Cin, 3, 3]) uploaded as float32, each matrix named `name`.
std::vector<GpuTensor> upload_winograd_weight(Gpu& g, const Tensor& weight, int out_tile, const std::string& name);
int64_t winograd_scratch_floats(const Conv2dShape& shape, int out_tile, int64_t budget_bytes);
struct WinogradScratch {
    GpuTensor input, products;
};
void conv2d_winograd(vk::CommandSequence& seq, const Conv2dShape& shape, const GpuTensor& x,
                     const std::vector<GpuTensor>& w_winograd, const GpuTensor& bias, const GpuTensor& y,
                     const WinogradScratch& scratch, const ConvViews& views = {}, const ConvEpilogue& epilogue = {});
// The Winograd twins of conv2d_upsample2 and conv2d_unpool2 (the same shapes and arguments, the
// weight and scratch of conv2d_winograd): the input transform reads the upsampled or unpooled
// input from the stored map. Scratch sizes come from the shape the conv sees (2 in_h x 2 in_w
// for the upsampling).
void conv2d_winograd_upsample2(vk::CommandSequence& seq, const Conv2dShape& shape, const GpuTensor& x,
                               const std::vector<GpuTensor>& w_winograd, const GpuTensor& bias, const GpuTensor& y,
                               const WinogradScratch& scratch, const ConvViews& views = {},
                               const ConvEpilogue& epilogue = {});
void conv2d_winograd_unpool2(vk::CommandSequence& seq, const Conv2dShape& shape, int pooled_h, int pooled_w,
                             const GpuTensor& x, const GpuTensor& offsets, const std::vector<GpuTensor>& w_winograd,
                             const GpuTensor& bias, const GpuTensor& y, const WinogradScratch& scratch,
                             const ConvViews& views = {}, const ConvEpilogue& epilogue = {});

// Max-pool KxK, stride s, -inf padding p (PyTorch max_pool2d, floor mode) on tokens: x
// [H*W, in_stride channels] read at channel in_offset, y [OH*OW, C] dense; C % 4 == 0.
struct MaxPoolShape {
    int channels = 0, in_h = 0, in_w = 0, kernel = 3, stride = 2, pad = 1, in_stride = 0, in_offset = 0;
    int out_h() const { return (in_h + 2 * pad - kernel) / stride + 1; }
    int out_w() const { return (in_w + 2 * pad - kernel) / stride + 1; }
};
void maxpool2d(vk::CommandSequence& seq, const MaxPoolShape& shape, const GpuTensor& x, const GpuTensor& y);

// FuseNet's 2x2 stride-2 max-pool with indices (floor mode; the first maximum in row-major
// window order wins): x [H*W, C] -> y [(H/2)*(W/2), C] and offsets [(H/2)*(W/2), C/4] uint32
// (4 channels' dy*2+dx per uint, 2 bits each), float32 storage.
void maxpool2x2_indices(vk::CommandSequence& seq, const GpuTensor& x, int channels, int in_h, int in_w,
                        const GpuTensor& y, const GpuTensor& offsets);

// conv2d_gemm of max_unpool2d(x, offsets) (FuseNet's decoder) without storing the unpooled map:
// shape.in_h / in_w are the UNPOOLED size the conv sees (2 h or 2 h + 1), pooled_h / pooled_w
// the stored x's; offsets as maxpool2x2_indices writes them (shape.cin channels).
void conv2d_unpool2(vk::CommandSequence& seq, const Conv2dShape& shape, int pooled_h, int pooled_w, const GpuTensor& x,
                    const GpuTensor& offsets, const GpuTensor& w_gemm, const GpuTensor& bias, const GpuTensor& y,
                    const ConvViews& views = {}, const ConvEpilogue& epilogue = {});

// Depthwise KxK conv (stride 1, same padding) + bias (+ exact GELU) on tokens [H*W, C],
// C % 4 == 0; w_taps = dwconv_vec4_weight_layout(w): [K*K, C].
Tensor dwconv_vec4_weight_layout(const Tensor& weight);  // [C, 1, K, K] (PyTorch) -> [(ky, kx), C]
struct DwconvShape {
    int channels = 0, height = 0, width = 0;
    int kernel = 3;     // odd: same-size output
    bool gelu = false;  // exact GELU after the bias
};
void dwconv_vec4(vk::CommandSequence& seq, const DwconvShape& shape, const GpuTensor& x, const GpuTensor& w_taps,
                 const GpuTensor& bias, const GpuTensor& y);

// [C, H, W] -> tokens [H*W, channels_out], extra channels zero.
void chw_to_tokens(vk::CommandSequence& seq, const GpuTensor& x, int channels, int channels_out, const GpuTensor& y);

// A [C, H, W] image as the tokens of its block x block space-to-depth map, shifted by `pad`
// (shaders/space_to_depth.comp; token width space_to_depth_token_width): a conv of kernel K,
// stride `block` and padding `pad` of the image equals a conv of kernel `taps` = ceil(K / block),
// stride 1, no padding, over those tokens, with the weight space_to_depth_conv_weight(w, block).
struct SpaceToDepthShape {
    int block = 4, pad = 0;
    int blocks_h = 0, blocks_w = 0;  // the map: the conv's output size + taps - 1
    int taps = 0;
};
SpaceToDepthShape space_to_depth_for_conv(int height, int width, int kernel, int stride, int pad);
int space_to_depth_token_width(int channels, int block);  // block*block*channels rounded up to 4
void space_to_depth(vk::CommandSequence& seq, const GpuTensor& x, int channels, int height, int width,
                    const SpaceToDepthShape& s, const GpuTensor& y);
// The conv weight [Cout, token width, taps, taps] over the space-to-depth tokens that matches
// `w` [Cout, Cin, K, K] over the image (zero for taps past K and the token's padding).
Tensor space_to_depth_conv_weight(const Tensor& w, int block);

// Bilinear resize (align_corners = False) of [C,H,W] or tokens [H*W,C] (hwc).
struct ResizeShape {
    int channels = 0, in_h = 0, in_w = 0, out_h = 0, out_w = 0;
    bool hwc = false;         // token layout [H*W, C] in and out, instead of [C, H, W]
    bool accumulate = false;  // add into y instead of overwriting it
    bool relu = false;        // clamp the result at 0 (after accumulating)
};
void resize_bilinear(vk::CommandSequence& seq, const ResizeShape& shape, const GpuTensor& x, const GpuTensor& y);

// The folded decoder's tail (shaders/decoder_head.comp): logits[p] = relu(z1[p] + up(low_0)[p] +
// up(low_1)[p] + up(low_2)[p]) pred + pred_bias, up = bilinear to height x width. z1 [h*w, C],
// low[i] [low_h*low_w, C] tokens, pred [C, 4] (device layout, classes in columns), logits [h*w, 4].
struct DecoderHeadWeights {
    Tensor pred;       // [D, 4]: classes in columns, the rest zero
    Tensor pred_bias;  // [4]
};
// The prediction 1x1 conv [classes, D, 1, 1] + bias [classes] (classes <= 4) in decoder_head's layout.
DecoderHeadWeights decoder_head_weight_layout(const Tensor& weight, const Tensor& bias);
void decoder_head(vk::CommandSequence& seq, const GpuTensor& z1, int height, int width, const GpuTensor* const low[3],
                  const int low_h[3], const int low_w[3], const GpuTensor& pred, const GpuTensor& pred_bias,
                  const GpuTensor& logits);

// The folded form of a single-head attention block (one head of dim 64): kv is [M, 2C + 4] with
// K already multiplied by the query weight and the scale, V by the output projection, and
// column 2C a per-key score bias; out = softmax(q K^T + b) V + bias + residual.
struct AttentionFolded {
    const GpuTensor& bias;      // [C]
    const GpuTensor& residual;  // [N, C]
};
// Fused multi-head attention: q [N,C], kv [M,2C] -> out [N,C] (or the folded form above).
void attention(vk::CommandSequence& seq, const GpuTensor& q, const GpuTensor& kv, int heads, const GpuTensor& out,
               const AttentionFolded* folded = nullptr);

// OFF-Net cross-attention fusion: c1 = sigmoid(f)*x + x; s = c1 + (1-sigmoid(f))*y + y.
void cam_fusion(vk::CommandSequence& seq, const GpuTensor& x, const GpuTensor& y, const GpuTensor& f,
                const GpuTensor& c1, const GpuTensor& s);

}  // namespace offnet::gpu
