#version 450
#extension GL_GOOGLE_include_directive : require
// point_projection: LiDAR points -> sparse depth, mirroring reference/ops/point_projection.cpp
// (project_points + sparse_depth) bit for bit.
// Bindings: 0 points { uint n; 3 x pad; float xyz[3 * n] }, 1 key image uint[H*W] (cleared to 0
// by the host: CommandSequence::fill_zero), 2 depth float[H*W].
// PROJECT (one invocation per point, grid-stride): keep filter, (su, sv, s) = M [x y z 1] in
// float32 in the reference's fixed order without FMA (`precise`), s > 0, u = roundEven(su/s)-1,
// v = roundEven(sv/s)-1 (round_half_even below; the quotients correctly rounded by portable_div),
// bounds tested on the floats; then the nearest point per pixel:
// atomicMax(key, ~floatBitsToUint(s)). Positive floats order like their bit patterns, so the
// largest complement is the smallest depth, and 0 (the cleared value) means "no point".
// RESOLVE (one invocation per pixel): depth = key == 0 ? 0 : uintBitsToFloat(~key).
#include "common.glsl"
#include "params/point_projection.h"
#include "portable_math.glsl"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer Points { uint n_points; uint h0, h1, h2; float xyz[]; };
layout(std430, binding = 1) buffer Keys { uint keys[]; };
layout(std430, binding = 2) buffer Depth { float depth[]; };
layout(push_constant) uniform Push { PointProjectionParams p; };

// roundEven from floor, not the builtin: lavapipe (Mesa 22.3) at an LP_NATIVE_VECTOR_WIDTH above
// the CPU's vectors (512 on AVX2) rounds ties away from zero (roundEven(8.5) = 9; caught by
// GpuProjection.FiltersAndEmptyScan). x - floor(x) is exact here: for x >= 0 by Sterbenz's lemma
// (or x < 1), and for -1 <= x < 0 the one inexact case still rounds the same way.
float round_half_even(float x) {
    precise float f = floor(x);
    precise float d = x - f;
    if (d > 0.5) return f + 1.0;
    if (d < 0.5) return f;
    return mod(f, 2.0) == 0.0 ? f : f + 1.0;
}

void main() {
    if (p.mode == POINT_PROJECTION_RESOLVE) {
        OFFNET_FOR_EACH_INDEX(i, p.width * p.height) {
            uint k = keys[i];
            depth[i] = k == 0u ? 0.0 : uintBitsToFloat(~k);
        }
        return;
    }
    OFFNET_FOR_EACH_INDEX(i, n_points) {
        float x = xyz[3u * i], y = xyz[3u * i + 1u], z = xyz[3u * i + 2u];
        precise float keep = ((p.keep_row[0] * x + p.keep_row[1] * y) + p.keep_row[2] * z) + p.keep_row[3];
        if (!(keep >= 0.0)) continue;
        precise float su = ((p.M[0] * x + p.M[1] * y) + p.M[2] * z) + p.M[3];
        precise float sv = ((p.M[4] * x + p.M[5] * y) + p.M[6] * z) + p.M[7];
        precise float s = ((p.M[8] * x + p.M[9] * y) + p.M[10] * z) + p.M[11];
        if (!(s > 0.0)) continue;
        // The quotients decide the pixel: correctly rounded, as on the CPU, whatever the driver's
        // division (the spec allows 2.5 ULP: a point near a pixel border would change pixel).
        precise float uf = round_half_even(portable_div(su, s)) - 1.0;
        precise float vf = round_half_even(portable_div(sv, s)) - 1.0;
        if (!(uf >= 0.0 && uf < float(p.width) && vf >= 0.0 && vf < float(p.height))) continue;
        uint pix = uint(vf) * p.width + uint(uf);
        atomicMax(keys[pix], ~floatBitsToUint(s));
    }
}
