// The safetensors header's JSON, parsed by nlohmann-json (the one JSON library of the engine and
// the tool) into the small Value tree the header reader walks. nlohmann checks the syntax, the
// escapes and the UTF-8; its SAX events build the tree here, adding what a hostile header needs:
// a nesting limit, a bound on the number of values for the text's size, and refusing a key given
// twice in one object (a DOM parse would keep the last silently; safetensors.cpp names a
// repeated tensor).
#include "reference/io/json_reader.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <unordered_set>
#include <vector>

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
// A parsed value costs about 100 bytes; a safetensors header has one per ~10 bytes of text. One
// per 5 bytes, plus a base, bounds memory at a small multiple of the text's size, and 2^20 values
// (about 100 MB) bound it outright: the largest network here, SNE-RoadSeg, has about 21000.
constexpr size_t kBaseValues = 4096;
constexpr size_t kBytesPerValue = 5;
constexpr size_t kMaxValues = size_t(1) << 20;

// nlohmann's SAX events straight into the Value tree: members stay in file order, a repeated key
// is found with a hash set per open object (linear in the header, where ordered_json's lookups
// would be quadratic on a header with many metadata keys), and the limits above are enforced.
// Pointers into the tree stay valid: an open container is the last element of its parent, and a
// parent receives nothing while a child is open.
class TreeBuilder final : public nlohmann::json::json_sax_t {
public:
    TreeBuilder(const std::string& where, size_t max_values, const std::string& unstored)
        : where_(where), unstored_(unstored), values_left_(max_values) {}
    Value take() { return std::move(root_); }

    bool null() override { return put(Value{}) != nullptr; }
    bool boolean(bool b) override {
        Value v;
        v.type = Type::Bool;
        v.boolean = b;
        return put(std::move(v)) != nullptr;
    }
    bool number_integer(number_integer_t i) override {
        Value v;
        v.type = Type::Number;
        v.is_integer = true;
        v.integer = i;
        v.text = std::to_string(i);
        return put(std::move(v)) != nullptr;
    }
    bool number_unsigned(number_unsigned_t u) override {
        Value v;
        v.type = Type::Number;
        v.is_integer = u <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max());
        v.integer = v.is_integer ? static_cast<int64_t>(u) : 0;
        v.text = std::to_string(u);
        return put(std::move(v)) != nullptr;
    }
    bool number_float(number_float_t, const string_t& text) override {
        Value v;  // 1.0, 1e3 and integers past uint64: a number, never an exact integer
        v.type = Type::Number;
        v.text = text;
        return put(std::move(v)) != nullptr;
    }
    bool string(string_t& s) override {
        if (in_unstored()) return true;  // a metadata value: checked (a string), not kept
        Value v;
        v.type = Type::String;
        v.text = std::move(s);
        return put(std::move(v)) != nullptr;
    }
    bool binary(binary_t&) override { throw fail("binary values are not JSON"); }
    bool start_object(std::size_t) override {
        if (in_unstored()) throw fail(unstored_ + " entry \"" + pending_key_ + "\" is an object, expected a string");
        const bool unstored = open_.size() == 1 && !unstored_.empty() && pending_key_ == unstored_;
        open(Type::Object);
        unstored_open_ = unstored_open_ || unstored;
        return true;
    }
    bool key(string_t& k) override {
        if (!keys_.back().insert(k).second) throw fail("key \"" + k + "\" appears twice in one object");
        pending_key_ = std::move(k);
        return true;
    }
    bool end_object() override {
        if (in_unstored()) unstored_open_ = false;
        open_.pop_back();
        keys_.pop_back();
        return true;
    }
    bool start_array(std::size_t) override { return open(Type::Array); }
    bool end_array() override {  // open() gave arrays an (unused) key set too
        open_.pop_back();
        keys_.pop_back();
        return true;
    }
    bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) override {
        throw fail(e.what());
    }

private:
    Error fail(const std::string& what) const { return Error(where_ + ": bad JSON: " + what); }
    // Inside the top-level member whose strings are checked, not kept: its object is open, at depth 2.
    bool in_unstored() const { return unstored_open_ && open_.size() == 2; }
    bool open(Type t) {
        if (open_.size() >= static_cast<size_t>(kMaxDepth)) throw fail("nested too deeply (more than 64 levels)");
        Value v;
        v.type = t;
        open_.push_back(put(std::move(v)));
        keys_.emplace_back();
        return true;
    }
    // Places `v` in the open container (or as the document) and returns where it now lives.
    Value* put(Value&& v) {
        if (in_unstored())
            throw fail(unstored_ + " entry \"" + pending_key_ + "\" is a JSON " + type_name(v.type) +
                       ", expected a string");
        if (values_left_-- == 0)
            throw fail("more values than any real header of this size holds (one per " +
                       std::to_string(kBytesPerValue) + " bytes, at most " + std::to_string(kMaxValues) +
                       "; SNE-RoadSeg's header has about 21000)");
        if (open_.empty()) {
            root_ = std::move(v);
            return &root_;
        }
        Value* parent = open_.back();
        if (parent->type == Type::Object) {
            parent->members.emplace_back(std::move(pending_key_), std::move(v));
            return &parent->members.back().second;
        }
        parent->items.push_back(std::move(v));
        return &parent->items.back();
    }

    const std::string& where_;
    const std::string& unstored_;
    bool unstored_open_ = false;
    size_t values_left_;
    Value root_;
    std::vector<Value*> open_;
    std::vector<std::unordered_set<std::string>> keys_;
    std::string pending_key_;
};

}  // namespace

Value parse(const std::string& text, const std::string& where, const std::string& unstored_string_map) {
    TreeBuilder builder(where, std::min(kMaxValues, kBaseValues + text.size() / kBytesPerValue), unstored_string_map);
    nlohmann::json::sax_parse(text, &builder);
    return builder.take();
}

}  // namespace offnet::json
