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

// Two adjacent output texels in one store (-DPAIR_STORE variants, which need shaderInt64): a
// u64vec4 of 32 bytes (fp32), or a u64vec2 of 16 (fp16 storage). On lavapipe every store with a
// varying address is a loop over the lanes (37% of the depthwise conv's time went to its stores,
// measured by skipping them), and one such store of two texels costs about what a store of one
// does (docs/lavapipe-performance.md, "Stores"). Index: the first texel's index / 2 (even).
#ifdef PAIR_STORE
#extension GL_ARB_gpu_shader_int64 : require
#ifdef STORE_F16
#define OFFNET_STORED_PAIR u64vec2
#define OFFNET_STORE_PAIR(a, b) u64vec2(packUint2x32(OFFNET_STORE_VEC4(a)), packUint2x32(OFFNET_STORE_VEC4(b)))
#else
#define OFFNET_STORED_PAIR u64vec4
#define OFFNET_STORE_PAIR(a, b)                                                                    \
    u64vec4(packUint2x32(floatBitsToUint((a).xy)), packUint2x32(floatBitsToUint((a).zw)),      \
            packUint2x32(floatBitsToUint((b).xy)), packUint2x32(floatBitsToUint((b).zw)))
#endif
#endif
#endif
