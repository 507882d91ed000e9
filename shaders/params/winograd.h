#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Winograd F(m x m, 3x3) convolution (3x3, stride 1, padding 1; m = 2 or 4) in three passes over a chunk of
// tile rows: winograd_input (V = B^T d B per n x n input tile, n = m + 2), n^2 GEMMs (gemm_vec4,
// one per transformed position), winograd_output (Y = A^T M A + epilogue). Counts in texels.
struct WinogradParams {
    uint height;      // the size the conv sees, which is its output size (stride 1, padding 1)
    uint width;
    uint tiles_w;     // ceil(width / m)
    uint tile_row0;   // first tile row of this chunk
    uint tile_rows;   // tile rows in this chunk
    uint channels4;   // input pass: Cin / 4; output pass: Cout / 4
    uint stride4;     // input pass: texels from one input pixel to the next; output: of Y
    uint offset4;     // texel of channel 0 in each pixel (channel-slice views)
    uint flags;       // output pass: LINEAR_* epilogue bits (params/linear.h)
    uint y_texel0;    // output pass: the texel of Y at which its binding starts
    // Input pass of winograd_input_up2 / _unpool2 only: the stored (pooled) size of the input;
    // up2: PyTorch's align_corners ratios float(src - 1) / float(seen - 1).
    uint src_h;
    uint src_w;
    float ratio_y;
    float ratio_x;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
