// Feeds a file to the JSONL records reader of `eval --records` / `--resume` / `merge`
// (apps/eval_records.cpp). Findings: crashes, sanitizer reports, any exception other than
// offnet::Error (a nlohmann type_error from a field of the wrong type included), and an accepted
// file that breaks what the reader promises: no frame before a header, no frame twice, a torn
// tail only at the end, each scored frame's two matrices set.
#include <set>

#include "eval_records.hpp"
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    offnet::cli::RecordFile rf;
    try {
        rf = offnet::cli::read_records(input.path());
    } catch (const offnet::Error&) {
        return 0;
    }
    FUZZ_CHECK(rf.frames.empty() || !rf.runs.empty());
    FUZZ_CHECK(rf.complete_bytes <= size);
    FUZZ_CHECK(rf.truncated_tail == (rf.complete_bytes < size));
    std::set<std::string> keys;
    for (const auto& f : rf.frames) {
        FUZZ_CHECK(keys.insert(f.key()).second);
        FUZZ_CHECK(f.skipped.empty() == (f.official.has_value() && f.full.has_value()));
    }
    return 0;
}
