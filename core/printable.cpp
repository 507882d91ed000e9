// printable(): text of unknown origin made safe for a terminal (offnet/error.hpp).
#include <cstdint>
#include <string>

#include "offnet/error.hpp"

namespace offnet {
namespace {

void append_escaped(std::string& out, uint8_t b) {
    static const char hex[] = "0123456789abcdef";
    out += "\\x";
    out += hex[b >> 4];
    out += hex[b & 15];
}

// Length of the well-formed UTF-8 sequence at s[i] (RFC 3629: no overlong forms, no surrogates,
// at most U+10FFFF), or 0.
size_t utf8_sequence_length(const std::string& s, size_t i) {
    const auto at = [&](size_t k) { return static_cast<uint8_t>(s[k]); };
    const uint8_t b = at(i);
    size_t n = 0;
    uint8_t lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
    if (b >= 0xC2 && b <= 0xDF)
        n = 2;
    else if (b >= 0xE0 && b <= 0xEF) {
        n = 3;
        if (b == 0xE0) lo = 0xA0;
        if (b == 0xED) hi = 0x9F;
    } else if (b >= 0xF0 && b <= 0xF4) {
        n = 4;
        if (b == 0xF0) lo = 0x90;
        if (b == 0xF4) hi = 0x8F;
    } else {
        return 0;
    }
    if (i + n > s.size() || at(i + 1) < lo || at(i + 1) > hi) return 0;
    for (size_t k = 2; k < n; ++k)
        if (at(i + k) < 0x80 || at(i + k) > 0xBF) return 0;
    return n;
}

}  // namespace

std::string printable(const std::string& text, bool keep_newlines) {
    std::string out;
    out.reserve(text.size());
    for (size_t i = 0; i < text.size();) {
        const auto b = static_cast<uint8_t>(text[i]);
        if (b < 0x80) {
            const bool layout = keep_newlines && (b == '\n' || b == '\t');
            if ((b < 0x20 && !layout) || b == 0x7F)
                append_escaped(out, b);
            else
                out += static_cast<char>(b);
            ++i;
            continue;
        }
        const size_t n = utf8_sequence_length(text, i);
        // U+0080..U+009F, the C1 controls (0xC2 0x80..0x9F), act like ESC on some terminals.
        const bool c1 = n == 2 && b == 0xC2 && static_cast<uint8_t>(text[i + 1]) <= 0x9F;
        if (n == 0 || c1) {
            append_escaped(out, b);
            ++i;
            continue;
        }
        out.append(text, i, n);
        i += n;
    }
    return out;
}

}  // namespace offnet
