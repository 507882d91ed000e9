// The safetensors header's JSON, parsed by nlohmann-json (the one JSON library of the engine and
// the tool) into the small Value tree the header reader walks. nlohmann checks the syntax, the
// escapes and the UTF-8; a parser callback adds what a hostile header needs on top: a nesting
// limit, a bound on the number of values for the text's size, and refusing a key given twice in
// one object (nlohmann would keep the last silently; safetensors.cpp names a repeated tensor).
#include "model/io/json_reader.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <limits>
#include <set>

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

using Json = nlohmann::ordered_json;  // members in file order

constexpr int kMaxDepth = 64;  // a header is 3 levels deep; bounds recursion on hostile input
// A parsed value costs tens of bytes; a safetensors header has one per ~7 bytes of text. One per
// 5 bytes, plus a base, bounds memory at a small multiple of the text's size whatever it is.
constexpr size_t kBaseValues = 4096;
constexpr size_t kBytesPerValue = 5;

Value convert(const Json& j) {
    Value v;
    switch (j.type()) {
        case Json::value_t::null: break;
        case Json::value_t::boolean:
            v.type = Type::Bool;
            v.boolean = j.get<bool>();
            break;
        case Json::value_t::number_integer:
            v.type = Type::Number;
            v.is_integer = true;
            v.integer = j.get<int64_t>();
            v.text = std::to_string(v.integer);
            break;
        case Json::value_t::number_unsigned: {
            v.type = Type::Number;
            const uint64_t u = j.get<uint64_t>();
            v.is_integer = u <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
            v.integer = v.is_integer ? static_cast<int64_t>(u) : 0;
            v.text = std::to_string(u);
            break;
        }
        case Json::value_t::number_float:
            // 1.0, 1e3 and integers past uint64: a number, never an exact integer.
            v.type = Type::Number;
            v.text = j.dump();
            break;
        case Json::value_t::string:
            v.type = Type::String;
            v.text = j.get<std::string>();
            break;
        case Json::value_t::array:
            v.type = Type::Array;
            v.items.reserve(j.size());
            for (const auto& item : j) v.items.push_back(convert(item));
            break;
        case Json::value_t::object:
            v.type = Type::Object;
            v.members.reserve(j.size());
            for (const auto& [key, item] : j.items()) v.members.emplace_back(key, convert(item));
            break;
        default: throw Error("JSON value of an unsupported kind (binary)");
    }
    return v;
}

}  // namespace

Value parse(const std::string& text, const std::string& where) {
    size_t values_left = kBaseValues + text.size() / kBytesPerValue;
    std::vector<std::set<std::string>> keys;  // the keys of each open object
    const auto fail = [&](const std::string& what) { return Error(where + ": bad JSON: " + what); };
    const Json::parser_callback_t check = [&](int depth, nlohmann::json::parse_event_t event, Json& parsed) {
        using E = nlohmann::json::parse_event_t;
        if (depth > kMaxDepth) throw fail("nested too deeply (more than 64 levels)");
        switch (event) {
            case E::object_start: keys.emplace_back(); break;
            case E::object_end:
                if (!keys.empty()) keys.pop_back();
                break;
            case E::key:
                if (!keys.back().insert(parsed.get<std::string>()).second)
                    throw fail("key \"" + parsed.get<std::string>() + "\" appears twice in one object");
                break;
            case E::value:
                if (values_left-- == 0)
                    throw fail("more values than a text of this size holds in any real header (one per " +
                               std::to_string(kBytesPerValue) + " bytes)");
                break;
            default: break;
        }
        return true;
    };
    Json doc;
    try {
        doc = Json::parse(text, check);
    } catch (const nlohmann::json::exception& e) {
        throw fail(e.what());
    }
    return convert(doc);
}

}  // namespace offnet::json
