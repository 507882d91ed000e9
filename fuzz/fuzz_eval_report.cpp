// Feeds text to the eval report reader `offnet merge` uses (apps/eval_report.cpp: parse_json, then
// summary_from_report). Findings: crashes, sanitizer reports (deep nesting included), any
// exception other than offnet::Error (a nlohmann type_error or out_of_range from a field of the
// wrong type included), and an accepted report whose sums break their promise: the total is the
// sum of the sequences, and every count fits.
#include "eval_report.hpp"
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    offnet::cli::EvalSummary s;
    try {
        s = offnet::cli::summary_from_report(offnet::cli::parse_json(text, "fuzz input"), "fuzz input");
    } catch (const offnet::Error&) {
        return 0;
    }
    size_t frames = 0;
    offnet::Confusion sum;
    for (const auto& kv : s.per_sequence_frames) {
        FUZZ_CHECK(frames + kv.second >= frames);  // no wrap-around
        frames += kv.second;
    }
    for (const auto& kv : s.per_sequence) sum += kv.second;  // refuses a sum past 2^64 itself
    FUZZ_CHECK(frames == s.scored && sum == s.total);
    return 0;
}
