#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Dense depth from a host triangulation (model/ref/depth_completion.cpp rasterize_triangulation).
// Triangle buffer: { uint n; 3 x pad; uint tri[9 * n] } with per triangle ax, ay, bx, by, cx, cy
// (int pixel positions) and da, db, dc (float bits).
struct DepthRasterizeParams {
    uint width;
    uint height;
    uint mode;  // DEPTH_RASTERIZE_* below
    uint pad0;
};
OFFNET_PARAMS_END
#define DEPTH_RASTERIZE_OWNERS 0u       // one invocation per triangle: atomicMax(~index) per covered pixel
#define DEPTH_RASTERIZE_INTERPOLATE 1u  // one invocation per pixel: barycentric depth from its owner
#define DEPTH_RASTERIZE_TRI_WORDS 9u
