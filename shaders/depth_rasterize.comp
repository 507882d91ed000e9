#version 450
#extension GL_EXT_samplerless_texture_functions : require  // textureBuffer, see docs/portability.md
#extension GL_GOOGLE_include_directive : require
// depth_rasterize: barycentric interpolation over a host triangulation, mirroring
// rasterize_triangulation (reference/ops/depth_completion.cpp).
// Bindings: 0 triangles as RGBA32UI texels (header texel, then 3 per triangle:
// params/depth_rasterize.h), 1 owner uint[H*W] (cleared to 0 by the host), 2 depth float[H*W].
// Texel fetches, not storage loads: on lavapipe three vector fetches beat nine scalar loads.
// OWNERS (one invocation per triangle, grid-stride): skip area <= 0, walk the bounding box
// clamped to the image, and for every pixel with all three integer edge functions >= 0 do
// atomicMax(owner, ~t): the largest complement is the smallest triangle index, which is the
// reference's owner of pixels on shared edges and vertices; 0 = no triangle.
// INTERPOLATE (one invocation per pixel): 0 outside every triangle, else
//   ((float(e0) * da + float(e1) * db) + float(e2) * dc) / float(area)   (precise, no FMA; the
//   division correctly rounded by portable_div).
// Edge functions fit in int32: |e| < 2 * W * H <= 2^27 (the reference allows W * H <= 2^26).
#include "common.glsl"
#include "portable_math.glsl"
#include "params/depth_rasterize.h"

layout(local_size_x = 64) in;
OFFNET_UINT_INPUT(0, Tris)
layout(std430, binding = 1) buffer Owner { uint owner[]; };
layout(std430, binding = 2) buffer Depth { float depth[]; };
layout(push_constant) uniform Push { DepthRasterizeParams p; };

int edge_fn(ivec2 a, ivec2 b, ivec2 q) { return (b.x - a.x) * (q.y - a.y) - (b.y - a.y) * (q.x - a.x); }

int tri_texel(uint t) { return int(1u + t * DEPTH_RASTERIZE_TRI_TEXELS); }

// Triangle t's vertices and vertex depths (OWNERS leaves the depths unused: the compiler drops
// their fetch).
void load_tri(uint t, out ivec2 a, out ivec2 b, out ivec2 c, out vec3 depths) {
    const uvec4 t0 = OFFNET_FETCH_UVEC4(Tris, tri_texel(t)), t1 = OFFNET_FETCH_UVEC4(Tris, tri_texel(t) + 1),
                t2 = OFFNET_FETCH_UVEC4(Tris, tri_texel(t) + 2);
    a = ivec2(t0.xy);
    b = ivec2(t0.zw);
    c = ivec2(t1.xy);
    depths = vec3(uintBitsToFloat(t1.z), uintBitsToFloat(t1.w), uintBitsToFloat(t2.x));
}

void main() {
    if (p.mode == DEPTH_RASTERIZE_OWNERS) {
        const uint n_tris = OFFNET_FETCH_UVEC4(Tris, 0).x;
        OFFNET_FOR_EACH_INDEX(t, n_tris) {
            ivec2 a, b, c;
            vec3 unused_depths;
            load_tri(t, a, b, c, unused_depths);
            if (edge_fn(a, b, c) <= 0) continue;
            int x0 = max(0, min(a.x, min(b.x, c.x))), x1 = min(int(p.width) - 1, max(a.x, max(b.x, c.x)));
            int y0 = max(0, min(a.y, min(b.y, c.y))), y1 = min(int(p.height) - 1, max(a.y, max(b.y, c.y)));
            for (int y = y0; y <= y1; ++y)
                for (int x = x0; x <= x1; ++x) {
                    ivec2 q = ivec2(x, y);
                    if (edge_fn(b, c, q) < 0 || edge_fn(c, a, q) < 0 || edge_fn(a, b, q) < 0) continue;
                    atomicMax(owner[uint(y) * p.width + uint(x)], ~t);
                }
        }
        return;
    }
    OFFNET_FOR_EACH_INDEX(i, p.width * p.height) {
        uint o = owner[i];
        if (o == 0u) {
            depth[i] = 0.0;
            continue;
        }
        ivec2 a, b, c;
        vec3 d;
        load_tri(~o, a, b, c, d);
        ivec2 q = ivec2(int(i % p.width), int(i / p.width));
        precise float num = (float(edge_fn(b, c, q)) * d.x + float(edge_fn(c, a, q)) * d.y) + float(edge_fn(a, b, q)) * d.z;
        // Correctly rounded, as on the CPU: a driver's division may be 2.5 ULP off.
        const float v = portable_div(num, float(edge_fn(a, b, c)));
        depth[i] = v;
    }
}
