// Feeds text to the JSON parser (reference/io/json_reader.cpp) that reads safetensors headers.
// Findings: crashes, sanitizer reports (stack overflow from deep nesting included), allocations
// beyond -rss_limit_mb, any exception other than offnet::Error, and an integer flagged exact whose
// digits do not say so.
#include <cstdlib>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "reference/io/json_reader.hpp"

namespace {

// An integer the parser calls exact must read back the same from its text.
void check_numbers(const offnet::json::Value& v) {
    using offnet::json::Type;
    if (v.type == Type::Number && v.is_integer) FUZZ_CHECK(std::strtoll(v.text.c_str(), nullptr, 10) == v.integer);
    for (const auto& item : v.items) check_numbers(item);
    for (const auto& member : v.members) check_numbers(member.second);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    offnet::json::Value v;
    try {
        v = offnet::json::parse(text, "fuzz input");
    } catch (const offnet::Error&) {
        return 0;
    }
    check_numbers(v);
    return 0;
}
