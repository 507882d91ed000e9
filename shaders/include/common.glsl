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
// Read-only tensor inputs, declared OFFNET_VEC4_INPUT(binding, NAME) (float texels) or
// OFFNET_UINT_INPUT(binding, NAME) (integer tables) and read with OFFNET_FETCH(NAME, texel),
// OFFNET_FETCH_UVEC4 or OFFNET_FETCH_UINT (one 32-bit word of an R32UI table). Two forms:
// - default: uniform texel buffers (texelFetch). lavapipe runs them through its vectorised
//   sampler path, several times faster than storage-buffer loads with varying addresses; but a
//   view may hold only maxTexelBufferElements texels (65536 is the Vulkan minimum: one 256 x 256
//   single-texel map, far less than a 1280 x 704 activation).
// - -DSTORAGE_INPUTS (the `_ssbo` variants, shaders/variants.txt): read-only storage buffers of
//   32-bit words, bounded only by maxStorageBufferRange. CommandSequence::dispatch picks this
//   form where a texel view would exceed the device's limit (host/vk/command_sequence.cpp). A
//   texel is 4 words (fp32) or, where bit `binding` of the specialization constant
//   OFFNET_HALF_INPUTS is set (the host sets it for fp16-stored tensors), 2 words of packed
//   halves. The choice is a select, never a branch: the bit is a constant of the pipeline.
#ifdef STORAGE_INPUTS
layout(constant_id = 30) const uint OFFNET_HALF_INPUTS = 0u;
#define OFFNET_VEC4_INPUT(B, NAME) \
    layout(std430, binding = B) readonly buffer NAME##_block { uint NAME##_words[]; }; const uint NAME##_binding = B;
#define OFFNET_UINT_INPUT(B, NAME) layout(std430, binding = B) readonly buffer NAME##_block { uint NAME##_words[]; };
bool offnet_half_input(uint binding) { return ((OFFNET_HALF_INPUTS >> binding) & 1u) != 0u; }
// Word k (0..3) of texel t: fp32 4t + k; fp16 2t + min(k, 1) (words 2 and 3 read word 1 again,
// so no read passes the binding's end).
uint offnet_word(uint t, uint binding, uint k) {
    const uint h = offnet_half_input(binding) ? 1u : 0u;
    return (t << (2u - h)) + min(k, 3u - 2u * h);
}
vec4 offnet_texel(uint w0, uint w1, uint w2, uint w3, bool half_texel) {
    const vec4 f32 = uintBitsToFloat(uvec4(w0, w1, w2, w3));
    const vec4 f16 = vec4(unpackHalf2x16(w0), unpackHalf2x16(w1));
    return mix(f32, f16, bvec4(half_texel));
}
#define OFFNET_FETCH(NAME, I)                                                                     \
    offnet_texel(NAME##_words[offnet_word(uint(I), NAME##_binding, 0u)],                          \
                 NAME##_words[offnet_word(uint(I), NAME##_binding, 1u)],                          \
                 NAME##_words[offnet_word(uint(I), NAME##_binding, 2u)],                          \
                 NAME##_words[offnet_word(uint(I), NAME##_binding, 3u)], offnet_half_input(NAME##_binding))
#define OFFNET_FETCH_UVEC4(NAME, I)                                                               \
    uvec4(NAME##_words[4u * uint(I)], NAME##_words[4u * uint(I) + 1u], NAME##_words[4u * uint(I) + 2u], \
          NAME##_words[4u * uint(I) + 3u])
#define OFFNET_FETCH_UINT(NAME, I) NAME##_words[uint(I)]
#else
#define OFFNET_VEC4_INPUT(B, NAME) layout(binding = B) uniform textureBuffer NAME;
#define OFFNET_UINT_INPUT(B, NAME) layout(binding = B) uniform utextureBuffer NAME;
#define OFFNET_FETCH(NAME, I) texelFetch(NAME, int(I))
#define OFFNET_FETCH_UVEC4(NAME, I) texelFetch(NAME, int(I))
#define OFFNET_FETCH_UINT(NAME, I) texelFetch(NAME, int(I)).r
#endif

#endif
