#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Dense depth from a host triangulation (reference/ops/depth_completion.cpp rasterize_triangulation).
// Triangle buffer, read as RGBA32UI texels: texel 0 = (n, 0, 0, 0); triangle t is texels
// 1 + 3t .. 3 + 3t = (ax, ay, bx, by), (cx, cy, da, db), (dc, 0, 0, 0): int pixel positions and
// float bits of the vertex depths.
struct DepthRasterizeParams {
    uint width;
    uint height;
    uint mode;  // DEPTH_RASTERIZE_* below
    uint pad0;
};
OFFNET_PARAMS_END
#define DEPTH_RASTERIZE_OWNERS 0u       // one invocation per triangle: atomicMax(~index) per covered pixel
#define DEPTH_RASTERIZE_INTERPOLATE 1u  // one invocation per pixel: barycentric depth from its owner
#define DEPTH_RASTERIZE_TRI_TEXELS 3u  // uvec4 texels per triangle (after the header texel)
