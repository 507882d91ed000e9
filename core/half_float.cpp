#include "core/half_float.hpp"

#include <cstring>

namespace offnet::gpu {

uint16_t float_to_half(float f) {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    const uint32_t sign = (x >> 16) & 0x8000u;
    const uint32_t abs = x & 0x7FFFFFFFu;
    if (abs >= 0x7F800000u) return uint16_t(sign | 0x7C00u | (abs > 0x7F800000u ? 0x200u : 0u));  // inf, NaN
    if (abs >= 0x477FF000u) return uint16_t(sign | 0x7C00u);  // >= 65520 rounds past the largest half
    const int exp = int(abs >> 23) - 127;
    if (exp >= -14) {
        // Normal half: keep 10 mantissa bits, round the 13 dropped ones to nearest even. A carry
        // out of the mantissa correctly bumps the exponent.
        const uint32_t mant = abs & 0x7FFFFFu;
        uint32_t h = (uint32_t(exp + 15) << 10) | (mant >> 13);
        const uint32_t rest = mant & 0x1FFFu;
        if (rest > 0x1000u || (rest == 0x1000u && (h & 1u))) ++h;
        return uint16_t(sign | h);
    }
    if (exp < -25) return uint16_t(sign);  // below half the smallest subnormal: +-0
    // Subnormal half: value = m * 2^-24 with the implicit bit made explicit.
    const uint32_t mant = (abs & 0x7FFFFFu) | 0x800000u;
    const int shift = -exp - 14 + 13;  // 14..24 bits dropped
    uint32_t h = mant >> shift;
    const uint32_t rest = mant & ((1u << shift) - 1u), half_way = 1u << (shift - 1);
    if (rest > half_way || (rest == half_way && (h & 1u))) ++h;
    return uint16_t(sign | h);
}

float half_to_float(uint16_t h) {
    const uint32_t sign = uint32_t(h & 0x8000u) << 16;
    const uint32_t exp = (h >> 10) & 0x1Fu, mant = h & 0x3FFu;
    uint32_t x;
    if (exp == 0x1Fu) {
        x = sign | 0x7F800000u | (mant << 13);
    } else if (exp != 0) {
        x = sign | ((exp + 112u) << 23) | (mant << 13);
    } else if (mant == 0) {
        x = sign;
    } else {
        // Subnormal: normalise.
        int e = -1;
        uint32_t m = mant;
        do {
            ++e;
            m <<= 1;
        } while ((m & 0x400u) == 0);
        x = sign | (uint32_t(112 - e) << 23) | ((m & 0x3FFu) << 13);
    }
    float f;
    std::memcpy(&f, &x, 4);
    return f;
}

Tensor round_to_half(const Tensor& t) {
    Tensor out(t.shape);
    for (size_t i = 0; i < t.data.size(); ++i) out.data[i] = half_to_float(float_to_half(t.data[i]));
    return out;
}

}  // namespace offnet::gpu
