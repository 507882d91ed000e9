#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// resize_bilinear: align_corners = False (PyTorch F.interpolate / OpenCV INTER_LINEAR on float):
// src = (dst + 0.5) * in/out - 0.5, clamped at 0; neighbours clamped to the last row/column.
// Layouts: [C, H, W] or tokens [H*W, C] (RESIZE_HWC). RESIZE_ACCUMULATE adds into Y, RESIZE_RELU
// then clamps at 0.
// Work split: one invocation per output element (grid-stride loop).
// Variant resize_bilinear_vec4 (-DVEC4): tokens only, C a multiple of 4, X read as RGBA32F
// texels, one invocation per (output pixel, 4 channels): the decoder's upsampling.
#include "common.glsl"
#include "params/resize_bilinear.h"

layout(push_constant) uniform Push { ResizeBilinearParams p; };

#ifdef VEC4
layout(local_size_x = 64) in;
OFFNET_VEC4_INPUT(0, X4)  // [H*W, C/4] texels
layout(std430, binding = 1) buffer YBuf { vec4 Y4[]; };

void main() {
    const uint c4_count = p.channels / 4u;
    OFFNET_FOR_EACH_INDEX(idx, p.out_h * p.out_w * c4_count) {
        const uint c4 = idx % c4_count;
        const uint pix = idx / c4_count;
        const uint oy = pix / p.out_w, ox = pix % p.out_w;
        const float sy = max((float(oy) + 0.5) * (float(p.in_h) / float(p.out_h)) - 0.5, 0.0);
        const float sx = max((float(ox) + 0.5) * (float(p.in_w) / float(p.out_w)) - 0.5, 0.0);
        const uint y0 = min(uint(sy), p.in_h - 1), x0 = min(uint(sx), p.in_w - 1);
        const uint y1 = min(y0 + 1, p.in_h - 1), x1 = min(x0 + 1, p.in_w - 1);
        const float ly = sy - float(y0), lx = sx - float(x0);
        const vec4 v00 = OFFNET_FETCH(X4, (y0 * p.in_w + x0) * c4_count + c4);
        const vec4 v01 = OFFNET_FETCH(X4, (y0 * p.in_w + x1) * c4_count + c4);
        const vec4 v10 = OFFNET_FETCH(X4, (y1 * p.in_w + x0) * c4_count + c4);
        const vec4 v11 = OFFNET_FETCH(X4, (y1 * p.in_w + x1) * c4_count + c4);
        vec4 v = (1.0 - ly) * ((1.0 - lx) * v00 + lx * v01) + ly * ((1.0 - lx) * v10 + lx * v11);
        if ((p.flags & RESIZE_ACCUMULATE) != 0u) v += Y4[idx];
        if ((p.flags & RESIZE_RELU) != 0u) v = max(v, vec4(0.0));
        Y4[idx] = v;
    }
}
#else
layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) buffer YBuf { float Y[]; };

void main() {
    uint out_pixels = p.out_h * p.out_w;
    OFFNET_FOR_EACH_INDEX(idx, out_pixels * p.channels) {
        bool hwc = (p.flags & RESIZE_HWC) != 0u;
        uint c = hwc ? idx % p.channels : idx / out_pixels;
        uint pix = hwc ? idx / p.channels : idx % out_pixels;
        uint oy = pix / p.out_w;
        uint ox = pix % p.out_w;

        float sy = max((float(oy) + 0.5) * (float(p.in_h) / float(p.out_h)) - 0.5, 0.0);
        float sx = max((float(ox) + 0.5) * (float(p.in_w) / float(p.out_w)) - 0.5, 0.0);
        uint y0 = min(uint(sy), p.in_h - 1);
        uint x0 = min(uint(sx), p.in_w - 1);
        uint y1 = min(y0 + 1, p.in_h - 1);
        uint x1 = min(x0 + 1, p.in_w - 1);
        float ly = sy - float(y0);
        float lx = sx - float(x0);

        float v00, v01, v10, v11;
        if (hwc) {
            v00 = X[(y0 * p.in_w + x0) * p.channels + c];
            v01 = X[(y0 * p.in_w + x1) * p.channels + c];
            v10 = X[(y1 * p.in_w + x0) * p.channels + c];
            v11 = X[(y1 * p.in_w + x1) * p.channels + c];
        } else {
            uint plane = c * p.in_h * p.in_w;
            v00 = X[plane + y0 * p.in_w + x0];
            v01 = X[plane + y0 * p.in_w + x1];
            v10 = X[plane + y1 * p.in_w + x0];
            v11 = X[plane + y1 * p.in_w + x1];
        }
        float v = (1.0 - ly) * ((1.0 - lx) * v00 + lx * v01) + ly * ((1.0 - lx) * v10 + lx * v11);
        if ((p.flags & RESIZE_ACCUMULATE) != 0u) v += Y[idx];
        if ((p.flags & RESIZE_RELU) != 0u) v = max(v, 0.0);
        Y[idx] = v;
    }
}
#endif
