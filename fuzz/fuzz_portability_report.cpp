// Feeds text to the portability report reader and everything that reads a report back
// (apps/portability_report.cpp, portability_compare.cpp, portability_html.cpp): parse_json,
// portability_report_from_json, then validate --compare's comparison, both pairings, and the HTML
// page. The input is two reports, OLD and NEW, split at the first NUL byte (one report compared
// with itself where there is none). Findings: crashes, sanitizer reports, any exception other than
// offnet::Error (a nlohmann type_error from a field of the wrong type included), a comparison of a
// report with itself that finds a regression, and a comparison that counts regressions it does not
// list.
#include <cstring>

#include "cli.hpp"
#include "eval_report.hpp"
#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "portability_report.hpp"

namespace {

int listed_regressions(const offnet::cli::Json& out) {
    int n = 0;
    for (const auto& c : out["changes"]) n += c["regression"].get<bool>();
    return n;
}

// A report, or null where the reader refuses it (the expected failure).
offnet::cli::Json read_report(const std::string& text) {
    try {
        return offnet::cli::portability_report_from_json(offnet::cli::parse_json(text, "fuzz input"), "fuzz input");
    } catch (const offnet::Error&) {
        return nullptr;
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const char* text = reinterpret_cast<const char*>(data);
    const void* nul = std::memchr(text, 0, size);
    const size_t split = nul ? static_cast<size_t>(static_cast<const char*>(nul) - text) : size;
    const offnet::cli::Json old_report = read_report(std::string(text, split));
    const offnet::cli::Json new_report =
        nul ? read_report(std::string(text + split + 1, size - split - 1)) : old_report;
    if (old_report.is_null()) return 0;
    FUZZ_CHECK(!offnet::cli::portability_html(old_report).empty());
    const offnet::cli::CompareThresholds thresholds;
    for (const auto pairing : {offnet::cli::ComparePairing::by_key, offnet::cli::ComparePairing::by_storage}) {
        offnet::cli::Json out;
        try {
            const int self = offnet::cli::compare_portability_reports(old_report, old_report, thresholds, pairing, out);
            // By key, a report against itself changes nothing (by storage, configurations of one
            // storage pair up across keys and may differ).
            if (pairing == offnet::cli::ComparePairing::by_key) FUZZ_CHECK(self == 0);
            FUZZ_CHECK(listed_regressions(out) == self);
        } catch (const offnet::cli::UsageError&) {  // a key or cell twice: refused by name
        }
        if (new_report.is_null()) continue;
        out = offnet::cli::Json();
        try {
            const int regressions =
                offnet::cli::compare_portability_reports(old_report, new_report, thresholds, pairing, out);
            FUZZ_CHECK(listed_regressions(out) == regressions);
        } catch (const offnet::cli::UsageError&) {
        }
    }
    return 0;
}
