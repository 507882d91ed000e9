// A small JSON parser (private to model/io), enough for a safetensors header: objects, arrays,
// strings with escapes, integers and other numbers, true/false/null. Errors name the source and the
// byte offset.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace offnet::json {

enum class Type { Null, Bool, Number, String, Array, Object };

struct Value {
    Type type = Type::Null;
    bool boolean = false;
    std::string text;         // String: decoded UTF-8; Number: as written
    bool is_integer = false;  // Number fits int64 and has no fraction or exponent
    int64_t integer = 0;
    std::vector<Value> items;                            // Array
    std::vector<std::pair<std::string, Value>> members;  // Object, in file order

    const Value* find(const std::string& key) const;
};

const char* type_name(Type t);

Value parse(const std::string& text, const std::string& where);

}  // namespace offnet::json
