#version 450
#extension GL_GOOGLE_include_directive : require
// sne_normals: SNE surface normals (spec section 3), line for line with sne_pixel() in
// reference/ops/sne_normals.cpp, including its explicit branches for every case where the spec's
// formula relies on IEEE inf/NaN (cases (a)-(e) in that file's header): no inf or NaN is ever
// produced here, so a driver that assumes finite math computes the same thing.
// Bindings: 0 depth float[H*W] (metres, finite, >= 0, 0 = no data), 1 out float[3*H*W]
// (channels nx, ny, nz). One invocation per output pixel (grid-stride); X and Y of the pixel and
// its 8 neighbours are recomputed from Z (same float32 expression as the reference).
// Push-constant flags (params/sne_normals.h): SNE_SHIFT_CY (cy - 8); SNE_TWO_TAP (gradients from
// the two non-zero taps only; unset: the published conv2d, where a zero-depth pixel anywhere in
// the 3x3 window gives the fallback); SNE_MASK_Y (Z = Y = 0 where Y <= 0, X unchanged: the
// original SNE-RoadSeg), applied per loaded pixel by load_pixel().
// Variant sne_normals_vec4 (-DSTORE_VEC4, for H*W % 4 == 0): one invocation per 4 consecutive
// pixels (in row-major order, rows may wrap), each plane's 4 values stored as one vec4: on
// lavapipe every store with a varying address is a per-lane loop.
// Arithmetic is `precise` (no FMA, reference order). atan, sin and cos are portable_math.glsl's
// (add, subtract, multiply only), not the driver's, whose precision the Vulkan spec leaves loose
// enough to flip a normal's sign; only the divisions are the driver's (2.5 ULP).
#include "common.glsl"
#include "portable_math.glsl"
#include "params/sne_normals.h"

layout(local_size_x = 128) in;  // the most every Vulkan device runs
layout(std430, binding = 0) readonly buffer Depth { float Z[]; };
#ifdef STORE_VEC4
layout(std430, binding = 1) writeonly buffer Out { vec4 N4[]; };
#else
layout(std430, binding = 1) writeonly buffer Out { float N[]; };
#endif
layout(push_constant) uniform Push { SneNormalsParams p; };

// float32(3.141592657) = 0x40490FDB and float32 atan(+inf) = float32(pi / 2) = 0x3FC90FDB (exact literals).
const float kPi = 3.1415927410125732;
const float kHalfPi = 1.5707963705062866;
const int kNbrDv[8] = int[8](-1, -1, -1, 0, 0, 1, 1, 1);
const int kNbrDu[8] = int[8](-1, 0, 1, -1, 1, -1, 0, 1);

float coord_x(float z, int u, float cx) { precise float r = (z * (float(u) - cx)) / p.fx; return r; }
float coord_y(float z, int v, float cy) { precise float r = (z * (float(v) - cy)) / p.fx; return r; }  // sic: fx

// (X, Y, Z) of in-image pixel (v, u) as the formula sees them: X and Y from the depth as read,
// then with SNE_MASK_Y `Z[Y <= 0] = 0; Y[Y <= 0] = 0`.
vec3 load_pixel(int v, int u, float cy) {
    float z = Z[uint(v * int(p.width) + u)];
    float x = coord_x(z, u, p.cx), y = coord_y(z, v, cy);
    if ((p.flags & SNE_MASK_Y) != 0u && y <= 0.0) {
        z = 0.0;
        y = 0.0;
    }
    return vec3(x, y, z);
}

// Z only (as load_pixel, without X).
float load_z(int v, int u, float cy) {
    float z = Z[uint(v * int(p.width) + u)];
    if ((p.flags & SNE_MASK_Y) != 0u && coord_y(z, v, cy) <= 0.0) z = 0.0;
    return z;
}

vec3 sne_pixel(int v, int u, float cy) {
    const int w = int(p.width), h = int(p.height);
    const vec3 fallback = vec3(0.0, 0.0, -1.0);
    bool has_l = u > 0, has_r = u + 1 < w, has_t = v > 0, has_b = v + 1 < h;
    // Case (a): conv2d, an in-image pixel of the 3x3 window with Z == 0 (0 * inf = NaN).
    if ((p.flags & SNE_TWO_TAP) == 0u) {
        for (int qv = max(v - 1, 0); qv <= min(v + 1, h - 1); ++qv)
            for (int qu = max(u - 1, 0); qu <= min(u + 1, w - 1); ++qu)
                if (load_z(qv, qu, cy) == 0.0) return fallback;
    }
    // Case (a'): two-tap, an in-image 4-neighbour with Z == 0 (D = +inf).
    float z_l = 1.0, z_r = 1.0, z_t = 1.0, z_b = 1.0;  // 1.0: placeholder outside, not used
    if (has_l) z_l = load_z(v, u - 1, cy);
    if (has_r) z_r = load_z(v, u + 1, cy);
    if (has_t) z_t = load_z(v - 1, u, cy);
    if (has_b) z_b = load_z(v + 1, u, cy);
    if (z_l == 0.0 || z_r == 0.0 || z_t == 0.0 || z_b == 0.0) return fallback;
    precise float d_l = has_l ? 1.0 / z_l : 0.0;
    precise float d_r = has_r ? 1.0 / z_r : 0.0;
    precise float d_t = has_t ? 1.0 / z_t : 0.0;
    precise float d_b = has_b ? 1.0 / z_b : 0.0;
    precise float nx_t = (d_r - d_l) * p.fx;
    precise float ny_t = (d_b - d_t) * p.fy;

    // Cases (b) and (c).
    if (nx_t == 0.0 && ny_t == 0.0) return fallback;
    precise float at = nx_t == 0.0 ? (ny_t > 0.0 ? kHalfPi : -kHalfPi) : portable_atan(ny_t / nx_t);
    precise float phi = at + kPi;
    // cos(phi) and sin(phi) of the float32 phi, as -cos and -sin of delta = phi - pi: phi - kPi
    // is exact (Sterbenz), kPi - pi = 8.742278e-8 is added once, so delta's sign, and with it b's
    // (which decides the final flip below where theta's sign is fixed), is exact on any driver.
    precise float delta = (phi - kPi) + 8.742278e-8;
    precise float a = -portable_cos(delta);
    precise float b = -portable_sin(delta);

    vec3 P = load_pixel(v, u, cy);
    precise float sx = 0.0, sy = 0.0, sz = 0.0;
    for (int k = 0; k < 8; ++k) {
        int qv = v + kNbrDv[k], qu = u + kNbrDu[k];
        bool inside = qv >= 0 && qv < h && qu >= 0 && qu < w;  // outside: X = Y = Z = 0
        vec3 Q = vec3(0.0);
        if (inside) Q = load_pixel(qv, qu, cy);
        precise float Xd = P.x - Q.x;
        precise float Yd = P.y - Q.y;
        precise float Zd = P.z - Q.z;
        if (Zd == 0.0) continue;  // case (d): contributes (0, 0, 0)
        precise float nz_i = (nx_t * Xd + ny_t * Yd) / Zd;
        precise float n = sqrt((nx_t * nx_t + ny_t * ny_t) + nz_i * nz_i);
        sx += nx_t / n;
        sy += ny_t / n;
        sz += nz_i / n;
    }

    // Case (e).
    precise float num = sx * a + sy * b;
    precise float theta;
    if (sz == 0.0) {
        if (num == 0.0) return fallback;
        theta = num > 0.0 ? -kHalfPi : kHalfPi;
    } else {
        theta = -portable_atan(num / sz);
    }
    float st = portable_sin(theta);
    precise vec3 r = vec3(st * a, st * b, portable_cos(theta));
    if (r.y > 0.0) r = -r;
    return r;
}

void main() {
    uint plane = p.width * p.height;
    float cy = p.cy;
    if ((p.flags & SNE_SHIFT_CY) != 0u) {
        precise float shifted = p.cy - 8.0;
        cy = shifted;
    }
#ifdef STORE_VEC4
    const uint quads = plane / 4u;
    OFFNET_FOR_EACH_INDEX(q, quads) {
        const uint i = 4u * q;
        const vec3 n0 = sne_pixel(int(i / p.width), int(i % p.width), cy);
        const vec3 n1 = sne_pixel(int((i + 1u) / p.width), int((i + 1u) % p.width), cy);
        const vec3 n2 = sne_pixel(int((i + 2u) / p.width), int((i + 2u) % p.width), cy);
        const vec3 n3 = sne_pixel(int((i + 3u) / p.width), int((i + 3u) % p.width), cy);
        N4[q] = vec4(n0.x, n1.x, n2.x, n3.x);
        N4[quads + q] = vec4(n0.y, n1.y, n2.y, n3.y);
        N4[2u * quads + q] = vec4(n0.z, n1.z, n2.z, n3.z);
    }
#else
    OFFNET_FOR_EACH_INDEX(i, plane) {
        vec3 n = sne_pixel(int(i / p.width), int(i % p.width), cy);
        N[i] = n.x;
        N[plane + i] = n.y;
        N[2u * plane + i] = n.z;
    }
#endif
}
