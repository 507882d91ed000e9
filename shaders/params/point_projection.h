#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// LiDAR -> sparse depth (reference/ops/point_projection.cpp): the affine ProjectionParams map.
// The point count is not here: it is the header of the points buffer, so one recorded sequence
// serves scans of any size up to the buffer's capacity.
struct PointProjectionParams {
    float M[12];        // 3x4 row-major, pixel-homogeneous from LiDAR (ProjectionParams::M)
    float keep_row[4];  // keep if keep_row . [x y z 1] >= 0
    uint width;
    uint height;
    uint mode;          // POINT_PROJECTION_* below
    uint pad0;
};
OFFNET_PARAMS_END
#define POINT_PROJECTION_PROJECT 0u  // one invocation per point: atomicMax(~bits(depth)) per pixel
#define POINT_PROJECTION_RESOLVE 1u  // one invocation per pixel: uint image -> float depth, 0 empty
