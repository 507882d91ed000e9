#version 450
#extension GL_GOOGLE_include_directive : require
// conv2d: direct 2-D convolution, batch 1, any kernel / stride / padding / groups (depthwise
// included), optional bias and GELU.
// Layouts: input [Cin, H, W] or tokens [H*W, Cin] (CONV2D_INPUT_HWC); output [Cout, OH, OW] or
// tokens [OH*OW, Cout] (CONV2D_OUTPUT_HWC); weight [Cout, Cin/groups, KH, KW] (PyTorch).
// Work split: one invocation per output element (grid-stride loop); with token output the channel runs fastest,
// so neighbouring invocations read the same input pixels.
#include "common.glsl"
#include "gelu.glsl"
#include "params/conv2d.h"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer InBuf { float In[]; };
layout(std430, binding = 1) readonly buffer WBuf { float Wt[]; };
layout(std430, binding = 2) readonly buffer BiasBuf { float Bias[]; };
layout(std430, binding = 3) writeonly buffer OutBuf { float Out[]; };
layout(push_constant) uniform Push { Conv2dParams p; };

void main() {
    uint out_pixels = p.out_h * p.out_w;
    OFFNET_FOR_EACH_INDEX(idx, out_pixels * p.cout) {
        bool out_hwc = (p.flags & CONV2D_OUTPUT_HWC) != 0u;
        bool in_hwc = (p.flags & CONV2D_INPUT_HWC) != 0u;
        uint co = out_hwc ? idx % p.cout : idx / out_pixels;
        uint pix = out_hwc ? idx / p.cout : idx % out_pixels;
        uint oy = pix / p.out_w;
        uint ox = pix % p.out_w;

        uint cin_g = p.cin / p.groups;
        uint cout_g = p.cout / p.groups;
        uint g = co / cout_g;
        float acc = 0.0;
        for (uint ky = 0; ky < p.kernel_h; ++ky) {
            int iy = int(oy * p.stride_y + ky) - int(p.pad_y);
            if (iy < 0 || iy >= int(p.in_h)) continue;
            for (uint kx = 0; kx < p.kernel_w; ++kx) {
                int ix = int(ox * p.stride_x + kx) - int(p.pad_x);
                if (ix < 0 || ix >= int(p.in_w)) continue;
                uint in_pix = uint(iy) * p.in_w + uint(ix);
                for (uint ci = 0; ci < cin_g; ++ci) {
                    uint c = g * cin_g + ci;
                    float v = in_hwc ? In[in_pix * p.cin + c] : In[c * p.in_h * p.in_w + in_pix];
                    acc += v * Wt[((co * cin_g + ci) * p.kernel_h + ky) * p.kernel_w + kx];
                }
            }
        }
        if ((p.flags & CONV2D_HAS_BIAS) != 0u) acc += Bias[co];
        if ((p.flags & CONV2D_GELU) != 0u) acc = gelu(acc);
        Out[idx] = acc;
    }
}
