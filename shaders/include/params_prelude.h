// Lets one parameter struct per op be shared by GLSL (push constants, std430 scalars) and C++.
// Only 32-bit uint/int/float members, so both sides lay them out identically.
#ifndef OFFNET_PARAMS_PRELUDE_H
#define OFFNET_PARAMS_PRELUDE_H
#ifdef __cplusplus
#include <cstdint>
#define OFFNET_PARAMS_BEGIN namespace offnet { namespace params { using uint = uint32_t;
#define OFFNET_PARAMS_END } }
#else
#define OFFNET_PARAMS_BEGIN
#define OFFNET_PARAMS_END
#endif
#endif
