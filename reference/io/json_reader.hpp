// The safetensors header's JSON as a small tree (private to reference/io), parsed by nlohmann-json
// with a nesting limit, a bound on values per byte and a refusal of repeated keys. Errors name the
// source and, from nlohmann, the byte offset.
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

// `text` parsed. `unstored_string_map`: the name of a top-level member that must be a flat
// {string: string} object (safetensors' "__metadata__") and is checked but not kept (it comes
// back as an empty object): a header with millions of metadata strings costs their keys, not a
// tree. Errors name `where`.
Value parse(const std::string& text, const std::string& where, const std::string& unstored_string_map = "");

}  // namespace offnet::json
