// Per-frame records of `offnet eval --records F.jsonl` (JSON Lines): one header line per
// invocation ({"record": "run", identity, shard, ...}), then one line per frame as it is scored
// ({"record": "frame", sequence, frame, "official": [[tn, fp], [fn, tp]], "full": ...}, or
// "skipped": reason). Every line is written with one write() and flushed to the disk before the
// next frame, so a killed run loses at most the frame in flight; a last line without its newline
// (a write cut short) is ignored when the file is read back, and cut off before appending.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "eval_report.hpp"

namespace offnet::cli {

// The header of one invocation.
struct RecordRun {
    RunIdentity identity;
    FrameShard shard;
    std::string model_name;
    std::optional<PaperRow> paper_row;
    std::string paper_label;
    std::string device;
    Json info;
    size_t line = 0;  // 1-based line number in the file
};

struct RecordFile {
    std::string path;
    std::vector<RecordRun> runs;
    std::vector<FrameResult> frames;  // in file order
    uint64_t complete_bytes = 0;      // length of the file up to its last complete line
    bool truncated_tail = false;      // a last line without its newline was ignored
};

// Reads a records file. Errors (naming the file and line): unreadable, a complete line that is
// not JSON or not a record, a frame before any header, two headers that differ in identity or
// shard, a frame recorded twice.
RecordFile read_records(const std::string& path);

Json run_header(const RecordRun& run);
Json frame_record(const FrameResult& r);

// Appends lines to a records file, each durable before append() returns.
class RecordWriter {
public:
    // Opens `path` for appending (creating it), first cutting it to `keep_bytes` when it is
    // longer (the torn last line of a killed run). Errors name the file.
    RecordWriter(const std::string& path, uint64_t keep_bytes);
    ~RecordWriter();
    RecordWriter(const RecordWriter&) = delete;
    RecordWriter& operator=(const RecordWriter&) = delete;
    // One line (the JSON, compact, plus "\n"); WriteError naming the file on failure.
    void append(const Json& line);

private:
    std::string path_;
    int fd_ = -1;
};

}  // namespace offnet::cli
