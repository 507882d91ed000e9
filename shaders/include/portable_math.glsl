// sin, cos and atan from add, subtract and multiply alone (plus one division in atan's range
// reduction), for results that every conformant Vulkan driver reproduces. Why: the Vulkan spec
// bounds the driver's sin and cos only by an absolute error of 2^-11 inside [-pi, pi] (nothing
// outside), and atan by 4096 ULP, so a value near zero may come back with either sign: on
// SwiftShader 0.28% of an ORFD frame's SNE normals pointed the opposite way. SPIR-V's OpFAdd,
// OpFSub and OpFMul are correctly rounded; every expression here is `precise` (no contraction
// into FMAs), so the result is the same bits on any driver, within about 2 ULP of the correctly
// rounded value. The sign of each result is exact: sin and atan are odd, cos is positive on
// [-pi/2, pi/2]. Coefficients: the minimax polynomials of Cephes' single-precision sinf, cosf and
// atanf (Moshier), reimplemented here.
#ifndef OFFNET_PORTABLE_MATH_GLSL
#define OFFNET_PORTABLE_MATH_GLSL

// pi/2 as float32 (hi) plus the float32 nearest to the remainder (lo), and pi/4.
const float kPortableHalfPiHi = 1.5707963705062866;
const float kPortableHalfPiLo = -4.371139000186243e-08;
const float kPortableQuarterPi = 0.7853981852531433;

// sin(x) and cos(x) on |x| <= pi/4.
float portable_sin_kernel(float x) {
    precise float z = x * x;
    precise float poly = (-1.9515295891e-4 * z + 8.3321608736e-3) * z - 1.6666654611e-1;
    precise float r = x + x * z * poly;
    return r;
}
float portable_cos_kernel(float x) {
    precise float z = x * x;
    precise float poly = (2.443315711809948e-5 * z - 1.388731625493765e-3) * z + 4.166664568298827e-2;
    precise float r = (1.0 - 0.5 * z) + z * z * poly;
    return r;
}

// sin(x) and cos(x) for |x| <= pi/2 (plus a few ULP): outside pi/4, from pi/2 - |x| computed
// in two parts (Cody-Waite), so sin(pi/2 - e) keeps e's precision.
float portable_sin(float x) {
    const float ax = abs(x);
    if (ax <= kPortableQuarterPi) return portable_sin_kernel(x);
    precise float r = (kPortableHalfPiHi - ax) + kPortableHalfPiLo;
    const float s = portable_cos_kernel(r);
    return x < 0.0 ? -s : s;
}
float portable_cos(float x) {
    const float ax = abs(x);
    if (ax <= kPortableQuarterPi) return portable_cos_kernel(x);
    precise float r = (kPortableHalfPiHi - ax) + kPortableHalfPiLo;
    return portable_sin_kernel(r);
}

// atan(x) for every finite x: |x| > tan(3pi/8) from -1/|x| and pi/2, |x| > tan(pi/8) from
// (|x| - 1) / (|x| + 1) and pi/4 (the one division: the spec's 2.5 ULP), then the odd polynomial.
float portable_atan(float x) {
    const float ax = abs(x);
    float base = 0.0;
    precise float t = ax;
    if (ax > 2.414213562373095) {
        base = kPortableHalfPiHi;
        t = -1.0 / ax;
    } else if (ax > 0.4142135623730950) {
        base = kPortableQuarterPi;
        t = (ax - 1.0) / (ax + 1.0);
    }
    precise float z = t * t;
    precise float poly = ((8.05374449538e-2 * z - 1.38776856032e-1) * z + 1.99777106478e-1) * z - 3.33329491539e-1;
    precise float r = base + (t + t * z * poly);
    return x < 0.0 ? -r : r;
}

// a * b = p + e exactly (Dekker's product, Veltkamp's split at 2^12 + 1): p the rounded product,
// e its rounding error, from correctly rounded add and multiply alone (no FMA on every device).
// Exact while the products neither overflow nor underflow.
void portable_two_product(float a, float b, out float p, out float e) {
    precise float pp = a * b;
    precise float ca = 4097.0 * a;
    precise float ah = ca - (ca - a);
    precise float al = a - ah;
    precise float cb = 4097.0 * b;
    precise float bh = cb - (cb - b);
    precise float bl = b - bh;
    precise float ee = ((ah * bh - pp) + ah * bl + al * bh) + al * bl;
    p = pp;
    e = ee;
}

// a - q * b for a q near a / b: p is within a factor 2 of a, so a - p is exact (Sterbenz), and
// the one rounding left cannot reorder two candidates' residuals (they differ by ~ulp(q) * b).
float portable_division_residual(float a, float b, float q) {
    float p, e;
    portable_two_product(q, b, p, e);
    precise float r = (a - p) - e;
    return r;
}

// The driver's division; a test-only variant (-DOFFNET_SLOPPY_DIVISION) puts it 2 ULP off, which
// the Vulkan spec allows (2.5 ULP), to show that portable_div does not depend on it.
float portable_driver_div(float a, float b) {
    precise float q = a / b;
#ifdef OFFNET_SLOPPY_DIVISION
    if (q != 0.0 && !isinf(q) && !isnan(q))
        q = uintBitsToFloat(floatBitsToUint(q) + ((floatBitsToUint(a) & 1u) == 0u ? 2u : 0xFFFFFFFEu));
#endif
    return q;
}

// a / b correctly rounded (round to nearest) on any conformant driver, for results that decide
// something (a pixel index): the driver's quotient (within 2.5 ULP), one correction step from its
// exact residual, then the nearest of the corrected value and its two neighbours by exact
// residual. A binary quotient is never exactly halfway between two floats, so there is no tie.
// Zero, infinite and NaN quotients are the driver's.
float portable_div(float a, float b) {
    const float q0 = portable_driver_div(a, b);
    if (q0 == 0.0 || isinf(q0) || isnan(q0)) return q0;
    precise float q = q0 + portable_division_residual(a, b, q0) / b;
    if (q == 0.0 || isinf(q)) return q;
    float best = q;
    float best_residual = abs(portable_division_residual(a, b, q));
    const float below = uintBitsToFloat(floatBitsToUint(q) - 1u), above = uintBitsToFloat(floatBitsToUint(q) + 1u);
    const float below_residual = abs(portable_division_residual(a, b, below));
    if (below_residual < best_residual) {
        best = below;
        best_residual = below_residual;
    }
    if (abs(portable_division_residual(a, b, above)) < best_residual) best = above;
    return best;
}

#endif
