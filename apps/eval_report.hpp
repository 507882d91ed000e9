// What an evaluation ran and what it found, shared by `offnet eval` and `offnet merge`: the run's
// identity (compared field by field before results are merged or resumed), the summed confusion
// matrices, the printed table and the JSON report (schema "offnet-eval/2").
#pragma once
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "offnet/error.hpp"
#include "offnet/evaluation.hpp"
#include "offnet/model.hpp"
#include "offnet/orfd_dataset.hpp"
#include "report_json.hpp"

namespace offnet::cli {

// An integer read exactly: a JSON integer within T's range. nlohmann's get<T>() would convert a
// float (undefined past T's range: libFuzzer found 9.2e19 as a shard count), wrap a negative
// into an unsigned type and truncate a large value.
template <typename T>
T integer_value(const Json& v, const std::string& what) {
    static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
    using Limits = std::numeric_limits<T>;
    if (v.is_number_unsigned() && v.get<uint64_t>() <= static_cast<uint64_t>(Limits::max()))
        return static_cast<T>(v.get<uint64_t>());
    if (v.is_number_integer() && !v.is_number_unsigned() && std::is_signed_v<T> &&
        v.get<int64_t>() >= static_cast<int64_t>(Limits::min()) &&
        v.get<int64_t>() <= static_cast<int64_t>(Limits::max()))
        return static_cast<T>(v.get<int64_t>());
    throw Error(what + " is " + v.dump() + ", expected an integer from " + std::to_string(Limits::min()) + " to " +
                std::to_string(Limits::max()));
}

// Everything that changes the answer of a run. Two runs may be merged, and a run resumed, only
// when every field is equal; the data root and device may differ (machines mount data in
// different places and run different devices at the same parity bar).
struct RunIdentity {
    std::string model;           // architecture id ("offnet-b2", "sne-roadseg", ...) or "geometric"
    std::string weights_sha256;  // of the checkpoint file; "" for the geometric baseline
    int width = 0, height = 0;   // network input size
    std::string protocol;        // "official" / "full"
    std::string split;           // "testing", "sequence <name>", or "list <sha256 of the list file>"
    size_t frames_total = 0;     // frames of the split or list before sharding
    Json options;                // format, depth input, fp16 storage, geometric thresholds
};
Json identity_json(const RunIdentity& id);
// Throws Error naming `source` and the missing or malformed field.
RunIdentity identity_from_json(const Json& j, const std::string& source);
// Throws Error "<what>: <field> differs: <a> (in a_source) vs <b> (in b_source)".
void require_same_identity(const RunIdentity& a, const std::string& a_source, const RunIdentity& b,
                           const std::string& b_source, const std::string& what);

// A frame's result as a record holds it: both protocols' counts, or why it was skipped.
// What identifies a frame in records, resume and merge: split, sequence and name (the same
// sequence and timestamp can be in two splits of a --frames list).
inline std::string frame_key(const std::string& split, const std::string& sequence, const std::string& frame) {
    return (split.empty() ? "" : split + "/") + sequence + "/" + frame;
}

struct FrameResult {
    std::string split;  // "" for a sequence folder or one frame; the split of a root or a list's frame
    std::string sequence, frame;
    std::optional<Confusion> official, full;  // both set for a scored frame
    std::string skipped;                      // the reason, for a skipped frame
    std::string key() const { return frame_key(split, sequence, frame); }
};

struct SkippedFrame {
    std::string sequence, frame, reason;
};

// One run's (or several merged runs') results.
struct EvalSummary {
    RunIdentity identity;
    std::string model_name;  // "OFF-Net (MiT-b2)", "geometric baseline"
    std::optional<PaperRow> paper_row;
    std::string paper_label;           // "paper OFF-Net"
    std::vector<FrameShard> shards;    // the shards this covers (one for a run)
    std::vector<std::string> sources;  // merged files (merge only)
    std::vector<int> missing_shards;   // merge only: indices of the shard count not given
    Json info;                         // what ran where: tool, data, weights path, device
    Confusion total;
    std::map<std::string, Confusion> per_sequence;
    std::map<std::string, size_t> per_sequence_frames;
    std::vector<SkippedFrame> skipped;
    size_t scored = 0;
    size_t scored_this_run = 0;  // eval --resume: frames scored now, not read from the records
    double seconds = 0;          // wall time of the frames scored now (summed over merged runs)
    std::string device;

    // Adds a frame under the identity's protocol.
    void add(const FrameResult& r);
    double frames_per_second() const;
};

// The table `offnet eval` prints (and `offnet merge`, from the reports it merged).
void print_eval_table(const EvalSummary& s, const char* command);
Json eval_report_json(const EvalSummary& s);
// Reads an eval/merge --json report back (merge). Errors name the file and field.
EvalSummary summary_from_report(const Json& j, const std::string& source);

// Confusion as [[tn, fp], [fn, tp]] (rows ground truth, columns prediction) and back.
Json confusion_json(const Confusion& c);
Confusion confusion_from_json(const Json& j, const std::string& where);

// The paper's row as reports and records hold it ({label, unit, accuracy, ...} or null), and
// back (an Error naming `where` for a malformed one).
Json paper_row_json(const std::optional<PaperRow>& row, const std::string& label);
void paper_row_from_json(const Json& j, const std::string& where, std::optional<PaperRow>& row, std::string& label);
// {"index": I, "count": N} as reports and records hold it; an Error naming `where` unless
// 0 <= I < N.
FrameShard shard_from_json(const Json& j, const std::string& where);

// Runs `parse` on a JSON text; a syntax error becomes an Error naming `source`.
Json parse_json(const std::string& text, const std::string& source);
// A JSON file (require_input_file, then parse_json); errors name "<what> <path>".
Json read_json_file(const std::string& path, const std::string& what);

}  // namespace offnet::cli
