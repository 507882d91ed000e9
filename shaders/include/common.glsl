// Helpers shared by every shader. Include after #version and the include extension.
#ifndef OFFNET_COMMON_GLSL
#define OFFNET_COMMON_GLSL

// 1-D work over `total` items: a grid-stride loop on a 1-D grid of at most 65535 workgroups
// (host/gpu_tensor.cpp grid_for()). We do not spill into a 2-D grid: lavapipe (Mesa 22.3)
// mis-computed invocation ids past x = 65535 in rows y >= 1 (caught by
// tests/test_runtime.cpp ElementwiseChunksPastTheBindingLimit).
#define OFFNET_FOR_EACH_INDEX(idx, total) \
    for (uint idx = gl_GlobalInvocationID.x; idx < (total); idx += gl_NumWorkGroups.x * gl_WorkGroupSize.x)

// Storage of the vec4 tensors a shader writes: fp32 (a vec4 per 4 values), or with -DSTORE_F16
// (the `_f16` variants, shaders/variants.txt) four halves packed in a uvec2, which the next op
// reads back through an RGBA16F texel view as a vec4 of floats. Arithmetic stays fp32; packHalf2x16
// is core GLSL, so no fp16 device feature is needed.
#ifdef STORE_F16
#define OFFNET_STORED_VEC4 uvec2
#define OFFNET_STORE_VEC4(v) uvec2(packHalf2x16((v).xy), packHalf2x16((v).zw))
#else
#define OFFNET_STORED_VEC4 vec4
#define OFFNET_STORE_VEC4(v) (v)
#endif

#endif
