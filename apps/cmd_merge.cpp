// offnet merge: sums the confusion matrices of eval reports (--json) or records (--records) of
// shards of one run, after checking they are shards of the same run, and prints eval's table.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "cli.hpp"
#include "eval_records.hpp"
#include "eval_report.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/orfd_dataset.hpp"

namespace offnet::cli {
namespace {

// One input as a summary; `keys` gets the frames it holds (records only: a report lists only
// its skipped frames).
EvalSummary read_input(const std::string& path, std::set<std::string>* keys) {
    if (std::filesystem::path(path).extension() == ".jsonl") {
        const RecordFile rf = read_records(path);
        if (rf.runs.empty()) throw Error("records file " + path + ": no run header line (is it empty?)");
        const RecordRun& run = rf.runs.front();
        EvalSummary s;
        s.identity = run.identity;
        s.model_name = run.model_name;
        s.paper_row = run.paper_row;
        s.paper_label = run.paper_label;
        s.shards = {run.shard};
        s.device = run.device;
        s.info = run.info;
        for (const auto& f : rf.frames) {
            s.add(f);
            keys->insert(f.key());
        }
        if (rf.truncated_tail)
            note("merge: %s: ignored a torn last line (resume that shard to finish it)\n", path.c_str());
        return s;
    }
    if (std::filesystem::path(path).extension() != ".json")
        throw UsageError("merge " + path + ": expected an eval report (.json) or records file (.jsonl)");
    return summary_from_report(read_json_file(path, "eval report"), "eval report " + path);
}

}  // namespace

int run_merge(const Args& args) {
    const std::vector<std::string>& inputs = args.positional();
    if (inputs.empty()) throw UsageError("merge: give the eval reports (.json) or records (.jsonl) to merge");
    if (args.has("json")) require_output_location(args.get("json"), "--json");
    EvalSummary merged;
    std::map<int, std::string> shard_source;  // shard index -> the input that holds it
    std::map<std::string, std::string> frame_source;
    std::set<std::string> devices;
    Json infos = Json::array();
    for (size_t i = 0; i < inputs.size(); ++i) {
        const std::string& path = inputs[i];
        std::set<std::string> keys;
        EvalSummary s = read_input(path, &keys);
        if (i == 0) {
            merged.identity = s.identity;
            merged.model_name = s.model_name;
            merged.paper_row = s.paper_row;
            merged.paper_label = s.paper_label;
        } else {
            require_same_identity(merged.identity, inputs[0], s.identity, path, "merge");
        }
        for (const auto& sh : s.shards) {
            if (!merged.shards.empty() && sh.count != merged.shards.front().count)
                throw Error("merge: " + path + " is a shard of " + std::to_string(sh.count) + ", " +
                            shard_source.begin()->second + " of " + std::to_string(merged.shards.front().count));
            const auto [it, fresh] = shard_source.emplace(sh.index, path);
            if (!fresh)
                throw Error("merge: shard " + std::to_string(sh.index) + "/" + std::to_string(sh.count) +
                            " is in both " + it->second + " and " + path + " (its frames would count twice)");
            merged.shards.push_back(sh);
        }
        // An input holds at most its shards' blocks of the split: more (records of another shard's
        // frames, or a forged report) would be scored twice or not belong to the split at all.
        size_t block = 0;
        for (const auto& sh : s.shards) {
            const auto [begin, end] = shard_range(s.identity.frames_total, sh);
            block += end - begin;
        }
        const size_t held = s.scored + s.skipped.size();
        if (held > block)
            throw Error(
                "merge: " + path + " holds " + std::to_string(held) + " frames (scored or skipped), but its shard" +
                (s.shards.size() == 1
                     ? " " + std::to_string(s.shards.front().index) + "/" + std::to_string(s.shards.front().count)
                     : "s") +
                " of the " + std::to_string(s.identity.frames_total) + "-frame split hold " + std::to_string(block));
        for (const auto& k : keys) {
            const auto [it, fresh] = frame_source.emplace(k, path);
            if (!fresh) throw Error("merge: frame " + k + " is in both " + it->second + " and " + path);
        }
        merged.total += s.total;
        for (const auto& [seq, c] : s.per_sequence) {
            merged.per_sequence[seq] += c;
            merged.per_sequence_frames[seq] += s.per_sequence_frames[seq];
        }
        merged.skipped.insert(merged.skipped.end(), s.skipped.begin(), s.skipped.end());
        merged.scored += s.scored;
        merged.scored_this_run += s.scored_this_run;
        merged.seconds += s.seconds;
        merged.sources.push_back(path);
        devices.insert(s.device);
        infos.push_back({{"source", path}, {"device", s.device}, {"info", s.info}});
    }
    std::sort(merged.shards.begin(), merged.shards.end(),
              [](const FrameShard& a, const FrameShard& b) { return a.index < b.index; });
    const int count = merged.shards.front().count;
    for (int i = 0; i < count; ++i)
        if (!shard_source.count(i)) merged.missing_shards.push_back(i);
    if (!merged.missing_shards.empty() && !args.has("partial")) {
        std::string list;
        for (int i : merged.missing_shards) list += (list.empty() ? "" : ", ") + std::to_string(i);
        throw Error("merge: shard(s) " + list + " of " + std::to_string(count) +
                    " are missing: a partial split is not the split's result (--partial merges it anyway, "
                    "marked incomplete)");
    }
    merged.device = devices.size() == 1 ? *devices.begin() : "several devices (see info)";
    merged.info = {{"tool", tool_json()}, {"merged", infos}};
    print_eval_table(merged, "merge");
    if (args.has("json")) write_json_report(args.get("json"), eval_report_json(merged));
    return 0;
}

}  // namespace offnet::cli
