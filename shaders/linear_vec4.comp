#version 450
#extension GL_GOOGLE_include_directive : require
// linear_vec4: Y[M,N] = X[M,K] * WT[K,N] (+ bias[N]) (+ residual R[M,N]) (ReLU if asked), for
// K and N multiples of 4 (the host picks `linear` otherwise). WT is the weight stored
// transposed (K x N) on the device, so that four output columns are one vec4.
// Layouts: row-major float32. X and WT are read as RGBA32F texel buffers (texelFetch): on
// lavapipe that goes through the vectorised sampler path, while storage-buffer loads with varying
// addresses become per-lane loops; on GPUs texel fetches are cached reads as well.
// Work split: invocation i owns a block of ROWS rows x (COL4 * 4) columns of Y held in vec4
// accumulators (ROWS, COL4: specialization constants 0, 1). Invocations run along N first, so
// neighbouring invocations read the same X texels (a broadcast) and adjacent WT texels.
// Each k step: ROWS X-texels and 4*COL4 WT-texels feed ROWS*COL4*4 vec4 FMAs.
#include "common.glsl"
#include "params/linear.h"

layout(local_size_x = 64) in;
layout(constant_id = 0) const uint ROWS = 8;
layout(constant_id = 1) const uint COL4 = 2;
layout(binding = 0) uniform samplerBuffer X4;   // [M, K/4] texels
layout(binding = 1) uniform samplerBuffer WT4;  // [K, N/4] texels
layout(std430, binding = 2) readonly buffer BiasBuf { vec4 Bias4[]; };
layout(std430, binding = 3) readonly buffer ResBuf { vec4 Res4[]; };
layout(std430, binding = 4) writeonly buffer YBuf { vec4 Y4[]; };
layout(push_constant) uniform Push { LinearParams p; };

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
        // Rows / columns past the end read a clamped (valid) address and are never written.
        uint x_row[ROWS];
        for (uint r = 0u; r < ROWS; ++r) x_row[r] = min(m0 + r, p.M - 1u) * k4_count;
        uint w_col[COL4];
        for (uint c = 0u; c < COL4; ++c) w_col[c] = min(n4_0 + c, n4_count - 1u);
        for (uint k4 = 0u; k4 < k4_count; ++k4) {
            vec4 a[ROWS];
            for (uint r = 0u; r < ROWS; ++r) a[r] = texelFetch(X4, int(x_row[r] + k4));
            for (uint kk = 0u; kk < 4u; ++kk) {
                const uint wrow = (k4 * 4u + kk) * n4_count;
                for (uint c = 0u; c < COL4; ++c) {
                    vec4 b = texelFetch(WT4, int(wrow + w_col[c]));
                    for (uint r = 0u; r < ROWS; ++r) acc[r * COL4 + c] += a[r][kk] * b;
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
                Y4[m * n4_count + n4] = v;
            }
        }
    }
}
