// Helpers shared by every shader. Include after #version and the include extension.
#ifndef OFFNET_COMMON_GLSL
#define OFFNET_COMMON_GLSL

// 1-D work over `total` items: a grid-stride loop on a 1-D grid of at most 65535 workgroups
// (host/gpu_tensor.cpp grid_for()). We do not spill into a 2-D grid: lavapipe (Mesa 22.3)
// mis-computed invocation ids past x = 65535 in rows y >= 1 (caught by
// tests/test_runtime.cpp ElementwiseChunksPastTheBindingLimit).
#define OFFNET_FOR_EACH_INDEX(idx, total) \
    for (uint idx = gl_GlobalInvocationID.x; idx < (total); idx += gl_NumWorkGroups.x * gl_WorkGroupSize.x)

#endif
