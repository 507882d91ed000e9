#version 450
#extension GL_GOOGLE_include_directive : require
// gemm_vec4: Y[M,N] = A[M,K] * WT[K,N] (+ bias[N]) (+ residual R[M,N]) (ReLU if asked), K and N
// multiples of 4. Two variants (shaders/variants.txt):
//   linear_vec4 : A = X [M, K] row-major (nn.Linear on tokens).
//   conv2d_vec4 : (-DIM2COL) A = implicit im2col of a token-layout input In [H*W, Cin]: row m is
//                 output pixel (oy, ox), column k = (ky*KW + kx)*Cin + ci, zero where the kernel
//                 leaves the image. WT is the conv weight reordered to [(ky, kx, ci), Cout].
// WT is the weight stored transposed (K x N) on the device, so four output columns are a vec4.
// A and WT are read as RGBA32F texel buffers (texelFetch): on lavapipe that is the vectorised
// sampler path, while storage-buffer loads with varying addresses become per-lane loops.
// Work split: invocation i owns ROWS rows x (COL4 * 4) columns of Y in vec4 accumulators (ROWS,
// COL4: specialization constants 0, 1). Invocations run along N first, so neighbouring
// invocations read the same A texels (a broadcast) and adjacent WT texels.
#include "common.glsl"
#include "params/gemm_vec4.h"
#include "params/linear.h"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ROWS = 4;
layout(constant_id = 1) const uint COL4 = 4;
layout(binding = 0) uniform samplerBuffer A4;   // X [M, K/4] or In [H*W, Cin/4] texels
layout(binding = 1) uniform samplerBuffer WT4;  // [K, N/4] texels
layout(std430, binding = 2) readonly buffer BiasBuf { vec4 Bias4[]; };
layout(std430, binding = 3) readonly buffer ResBuf { vec4 Res4[]; };
layout(std430, binding = 4) writeonly buffer YBuf { vec4 Y4[]; };
layout(push_constant) uniform Push { GemmVec4Params p; };

void main() {
    const uint k4_count = p.K / 4u;
    const uint n4_count = p.N / 4u;
    const uint col_blocks = (n4_count + COL4 - 1u) / COL4;
    const uint row_blocks = (p.M + ROWS - 1u) / ROWS;
    OFFNET_FOR_EACH_INDEX(block, col_blocks * row_blocks) {
        const uint n4_0 = (block % col_blocks) * COL4;
        const uint m0 = (block / col_blocks) * ROWS;
        vec4 acc[ROWS * COL4];
        for (uint i = 0u; i < ROWS * COL4; ++i) acc[i] = vec4(0.0);
        uint w_col[COL4];
        for (uint c = 0u; c < COL4; ++c) w_col[c] = min(n4_0 + c, n4_count - 1u);
        // Rows past the end read a clamped (valid) row and are never written.
#ifdef IM2COL
        const uint cin4 = p.cin / 4u;
        int row_iy[ROWS];
        int row_ix[ROWS];
        for (uint r = 0u; r < ROWS; ++r) {
            const uint m = min(m0 + r, p.M - 1u);
            row_iy[r] = int((m / p.out_w) * p.stride) - int(p.pad);
            row_ix[r] = int((m % p.out_w) * p.stride) - int(p.pad);
        }
        uint k4 = 0u;
        for (uint ky = 0u; ky < p.kernel_h; ++ky) {
            for (uint kx = 0u; kx < p.kernel_w; ++kx) {
                int base[ROWS];  // texel index of (iy, ix, 0), or -1 in the zero padding
                for (uint r = 0u; r < ROWS; ++r) {
                    const int iy = row_iy[r] + int(ky), ix = row_ix[r] + int(kx);
                    const bool inside = iy >= 0 && iy < int(p.in_h) && ix >= 0 && ix < int(p.in_w);
                    base[r] = inside ? (iy * int(p.in_w) + ix) * int(cin4) : -1;
                }
                for (uint ci4 = 0u; ci4 < cin4; ++ci4, ++k4) {
                    vec4 a[ROWS];
                    for (uint r = 0u; r < ROWS; ++r)
                        a[r] = base[r] >= 0 ? texelFetch(A4, base[r] + int(ci4)) : vec4(0.0);
#else
        uint x_row[ROWS];
        for (uint r = 0u; r < ROWS; ++r) x_row[r] = min(m0 + r, p.M - 1u) * k4_count;
        {
            {
                for (uint k4 = 0u; k4 < k4_count; ++k4) {
                    vec4 a[ROWS];
                    for (uint r = 0u; r < ROWS; ++r) a[r] = texelFetch(A4, int(x_row[r] + k4));
#endif
                    for (uint kk = 0u; kk < 4u; ++kk) {
                        const uint wrow = (k4 * 4u + kk) * n4_count;
                        for (uint c = 0u; c < COL4; ++c) {
                            const vec4 b = texelFetch(WT4, int(wrow + w_col[c]));
                            for (uint r = 0u; r < ROWS; ++r) acc[r * COL4 + c] += a[r][kk] * b;
                        }
                    }
                }
            }
        }
        for (uint r = 0u; r < ROWS; ++r) {
            const uint m = m0 + r;
            if (m >= p.M) break;
            for (uint c = 0u; c < COL4; ++c) {
                const uint n4 = n4_0 + c;
                if (n4 >= n4_count) break;
                vec4 v = acc[r * COL4 + c];
                if ((p.flags & LINEAR_HAS_BIAS) != 0u) v += Bias4[n4];
                if ((p.flags & LINEAR_HAS_RESIDUAL) != 0u) v += Res4[m * n4_count + n4];
                if ((p.flags & LINEAR_RELU) != 0u) v = max(v, vec4(0.0));
#ifdef OFFNET_PERTURB
                v += vec4(1e-2);  // test-only variant: must be caught by offnet validate
#endif
                Y4[m * n4_count + n4] = v;
            }
        }
    }
}
