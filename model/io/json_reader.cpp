#include "model/io/json_reader.hpp"

#include "offnet/error.hpp"

namespace offnet::json {

const Value* Value::find(const std::string& key) const {
    for (const auto& [k, v] : members)
        if (k == key) return &v;
    return nullptr;
}

const char* type_name(Type t) {
    switch (t) {
        case Type::Null: return "null";
        case Type::Bool: return "boolean";
        case Type::Number: return "number";
        case Type::String: return "string";
        case Type::Array: return "array";
        case Type::Object: return "object";
    }
    return "?";
}

namespace {

constexpr int kMaxDepth = 64;  // a header is 3 levels deep; bounds recursion on hostile input
// A Value costs ~110 bytes (more while a vector doubles); a safetensors header has one per ~7
// bytes of text. One per 5 bytes, plus a base, bounds memory at ~45x the text's size whatever
// the text is (a flood of `0,` would otherwise cost 55x, and more with the vectors' slack).
constexpr size_t kBaseValues = 4096;
constexpr size_t kBytesPerValue = 5;

class Parser {
public:
    Parser(const std::string& s, const std::string& where)
        : s_(s), where_(where), values_left_(kBaseValues + s.size() / kBytesPerValue) {}

    Value document() {
        Value v = value(0);
        skip_space();
        if (pos_ != s_.size()) fail("unexpected text after the JSON value");
        return v;
    }

private:
    [[noreturn]] void fail(const std::string& what) const {
        throw Error(where_ + ": bad JSON at byte " + std::to_string(pos_) + ": " + what);
    }
    void skip_space() {
        while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r'))
            ++pos_;
    }
    char peek() {
        skip_space();
        if (pos_ >= s_.size()) fail("unexpected end of text");
        return s_[pos_];
    }
    void expect(char c) {
        if (peek() != c) fail(std::string("expected '") + c + "'");
        ++pos_;
    }
    void literal(const char* word) {
        for (const char* p = word; *p; ++p, ++pos_)
            if (pos_ >= s_.size() || s_[pos_] != *p) fail(std::string("expected '") + word + "'");
    }

    Value value(int depth) {
        if (depth > kMaxDepth) fail("nested too deeply");
        if (values_left_-- == 0)
            fail("more values than a text of this size holds in any real header (one per " +
                 std::to_string(kBytesPerValue) + " bytes)");
        Value v;
        char c = peek();
        if (c == '{') {
            v.type = Type::Object;
            ++pos_;
            if (peek() == '}') {
                ++pos_;
                return v;
            }
            while (true) {
                if (peek() != '"') fail("expected a string key");
                std::string key = string();
                expect(':');
                v.members.emplace_back(std::move(key), value(depth + 1));
                if (peek() == ',') {
                    ++pos_;
                    continue;
                }
                expect('}');
                return v;
            }
        }
        if (c == '[') {
            v.type = Type::Array;
            ++pos_;
            if (peek() == ']') {
                ++pos_;
                return v;
            }
            while (true) {
                v.items.push_back(value(depth + 1));
                if (peek() == ',') {
                    ++pos_;
                    continue;
                }
                expect(']');
                return v;
            }
        }
        if (c == '"') {
            v.type = Type::String;
            v.text = string();
            return v;
        }
        if (c == 't' || c == 'f') {
            v.type = Type::Bool;
            v.boolean = c == 't';
            literal(v.boolean ? "true" : "false");
            return v;
        }
        if (c == 'n') {
            literal("null");
            return v;
        }
        if (c == '-' || (c >= '0' && c <= '9')) return number();
        fail(std::string("unexpected character '") + c + "'");
    }

    Value number() {
        Value v;
        v.type = Type::Number;
        size_t start = pos_;
        if (s_[pos_] == '-') ++pos_;
        bool integral = true;
        auto digits = [&] {
            size_t d = pos_;
            while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
            if (pos_ == d) fail("malformed number");
        };
        digits();
        if (pos_ < s_.size() && s_[pos_] == '.') {
            ++pos_;
            integral = false;
            digits();
        }
        if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
            ++pos_;
            integral = false;
            if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
            digits();
        }
        v.text = s_.substr(start, pos_ - start);
        if (integral) {
            // Accumulate with an overflow check rather than trusting stoll's exceptions.
            bool negative = v.text[0] == '-';
            int64_t acc = 0;
            bool fits = true;
            for (size_t i = negative ? 1 : 0; i < v.text.size() && fits; ++i) {
                int d = v.text[i] - '0';
                fits = !__builtin_mul_overflow(acc, 10, &acc) && !__builtin_add_overflow(acc, negative ? -d : d, &acc);
            }
            v.is_integer = fits;
            v.integer = fits ? acc : 0;
        }
        return v;
    }

    void append_utf8(std::string& out, uint32_t cp) {
        if (cp < 0x80) {
            out += static_cast<char>(cp);
        } else if (cp < 0x800) {
            out += static_cast<char>(0xC0 | (cp >> 6));
            out += static_cast<char>(0x80 | (cp & 0x3F));
        } else if (cp < 0x10000) {
            out += static_cast<char>(0xE0 | (cp >> 12));
            out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (cp & 0x3F));
        } else {
            out += static_cast<char>(0xF0 | (cp >> 18));
            out += static_cast<char>(0x80 | ((cp >> 12) & 0x3F));
            out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
            out += static_cast<char>(0x80 | (cp & 0x3F));
        }
    }
    uint32_t hex4() {
        if (s_.size() - pos_ < 4) fail("truncated \\u escape");
        uint32_t v = 0;
        for (int i = 0; i < 4; ++i) {
            char h = s_[pos_++];
            v <<= 4;
            if (h >= '0' && h <= '9')
                v |= static_cast<uint32_t>(h - '0');
            else if (h >= 'a' && h <= 'f')
                v |= static_cast<uint32_t>(h - 'a' + 10);
            else if (h >= 'A' && h <= 'F')
                v |= static_cast<uint32_t>(h - 'A' + 10);
            else
                fail("bad hex digit in \\u escape");
        }
        return v;
    }

    // One multi-byte UTF-8 sequence, checked as RFC 3629 defines it (no overlong forms, no
    // surrogates, nothing past U+10FFFF): JSON text is UTF-8, and a name that is not cannot be
    // printed or compared reliably.
    void utf8_sequence(std::string& out) {
        const unsigned char c = static_cast<unsigned char>(s_[pos_]);
        const int n = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 0;
        if (n == 0 || c > 0xF4 || pos_ + n > s_.size()) fail("invalid UTF-8 in string");
        uint32_t cp = c & (0x7F >> n);
        for (int i = 1; i < n; ++i) {
            const unsigned char k = static_cast<unsigned char>(s_[pos_ + i]);
            if ((k & 0xC0) != 0x80) fail("invalid UTF-8 in string");
            cp = (cp << 6) | (k & 0x3F);
        }
        const uint32_t min[5] = {0, 0, 0x80, 0x800, 0x10000};
        if (cp < min[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp < 0xE000)) fail("invalid UTF-8 in string");
        out.append(s_, pos_, static_cast<size_t>(n));
        pos_ += static_cast<size_t>(n);
    }

    std::string string() {
        expect('"');
        std::string out;
        while (true) {
            if (pos_ >= s_.size()) fail("unterminated string");
            char c = s_[pos_++];
            if (c == '"') return out;
            if (static_cast<unsigned char>(c) < 0x20) fail("control character in string");
            if (static_cast<unsigned char>(c) >= 0x80) {
                --pos_;
                utf8_sequence(out);
                continue;
            }
            if (c != '\\') {
                out += c;
                continue;
            }
            if (pos_ >= s_.size()) fail("unterminated escape");
            char e = s_[pos_++];
            switch (e) {
                case '"': out += '"'; break;
                case '\\': out += '\\'; break;
                case '/': out += '/'; break;
                case 'b': out += '\b'; break;
                case 'f': out += '\f'; break;
                case 'n': out += '\n'; break;
                case 'r': out += '\r'; break;
                case 't': out += '\t'; break;
                case 'u': {
                    uint32_t cp = hex4();
                    if (cp >= 0xD800 && cp < 0xDC00) {  // surrogate pair
                        if (s_.compare(pos_, 2, "\\u") != 0) fail("unpaired surrogate in \\u escape");
                        pos_ += 2;
                        uint32_t lo = hex4();
                        if (lo < 0xDC00 || lo >= 0xE000) fail("bad low surrogate in \\u escape");
                        cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
                    }
                    append_utf8(out, cp);
                    break;
                }
                default: fail(std::string("unknown escape '\\") + e + "'");
            }
        }
    }

    const std::string& s_;
    const std::string& where_;
    size_t pos_ = 0;
    size_t values_left_;
};

}  // namespace

Value parse(const std::string& text, const std::string& where) { return Parser(text, where).document(); }

}  // namespace offnet::json
