#version 450
#extension GL_GOOGLE_include_directive : require
// resize_bilinear: align_corners = False (PyTorch F.interpolate / OpenCV INTER_LINEAR on float):
// src = (dst + 0.5) * in/out - 0.5, clamped at 0; neighbours clamped to the last row/column.
// Layouts: [C, H, W] or tokens [H*W, C] (RESIZE_HWC). RESIZE_ACCUMULATE adds into Y.
// Work split: one invocation per output element (grid-stride loop).
#include "common.glsl"
#include "params/resize_bilinear.h"

layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer XBuf { float X[]; };
layout(std430, binding = 1) buffer YBuf { float Y[]; };
layout(push_constant) uniform Push { ResizeBilinearParams p; };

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
        Y[idx] = v;
    }
}
