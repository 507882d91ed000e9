#include "eval_report.hpp"

#include <fstream>
#include <set>
#include <sstream>
#include <vector>

#include "offnet/file_io.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <type_traits>

#include "offnet/error.hpp"

namespace offnet::cli {
namespace {

constexpr const char* kSchema = "offnet-eval/2";

void print_row(const std::string& name, const Metrics& m) {
    std::printf("  %-22s %8.2f %9.2f %7.2f %8.2f %7.2f\n", name.c_str(), 100 * m.accuracy, 100 * m.precision,
                100 * m.recall, 100 * m.f_score, 100 * m.iou);
}

void put_metrics(Json& j, const Metrics& m) {
    j["accuracy"] = m.accuracy;
    j["precision"] = m.precision;
    j["recall"] = m.recall;
    j["f_score"] = m.f_score;
    j["iou"] = m.iou;
}

const Json& field(const Json& j, const char* name, const std::string& source) {
    if (!j.is_object() || !j.contains(name)) throw Error(source + ": no field \"" + name + "\"");
    return j.at(name);
}

template <typename T>
T get_field(const Json& j, const char* name, const std::string& source) {
    const Json& v = field(j, name, source);
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
        return integer_value<T>(v, source + ": field \"" + name + "\"");
    } else {
        try {
            return v.get<T>();
        } catch (const nlohmann::json::exception&) {
            throw Error(source + ": field \"" + name + "\" has the wrong type (" + v.dump() + ")");
        }
    }
}

std::string shard_str(const FrameShard& s) { return std::to_string(s.index) + "/" + std::to_string(s.count); }

}  // namespace

Json parse_json(const std::string& text, const std::string& source) {
    // Reports and records nest 4 levels; a hostile file nested a million deep would otherwise
    // reach recursive code (dump() in an error message) and overflow the stack.
    constexpr int kMaxDepth = 32;
    // A key given twice in one object is refused: nlohmann keeps the last copy, so a report or
    // record could otherwise say two things and be read as the second.
    std::vector<std::set<std::string>> keys;  // of each object being parsed
    const Json::parser_callback_t check = [&](int depth, nlohmann::json::parse_event_t event, Json& parsed) {
        if (depth > kMaxDepth)
            throw Error(source + ": JSON nested deeper than " + std::to_string(kMaxDepth) + " levels");
        using Event = nlohmann::json::parse_event_t;
        if (event == Event::object_start) keys.emplace_back();
        if (event == Event::object_end) keys.pop_back();
        if (event == Event::key && !keys.back().insert(parsed.get<std::string>()).second)
            throw Error(source + ": key \"" + printable(parsed.get<std::string>()) +
                        "\" appears twice in one object (which copy holds is unknowable)");
        return true;
    };
    try {
        return Json::parse(text, check);
    } catch (const nlohmann::json::exception& e) {
        throw Error(source + ": not valid JSON (" + e.what() + ")");
    }
}

Json read_json_file(const std::string& path, const std::string& what) {
    require_input_file(path, what);
    std::ifstream in(path, std::ios::binary);
    std::stringstream text;
    text << in.rdbuf();
    return parse_json(text.str(), what + " " + path);
}

Json confusion_json(const Confusion& c) { return Json::array({Json::array({c.tn, c.fp}), Json::array({c.fn, c.tp})}); }

Confusion confusion_from_json(const Json& j, const std::string& where) {
    // 2^48 pixels per count is a split of 4 million 8192x8192 frames. Sums of many inputs are
    // checked where they are added (Confusion::operator+= refuses one past 2^64).
    constexpr uint64_t kMaxCount = uint64_t(1) << 48;
    const auto bad = [&] {
        return Error(where + ": expected a confusion matrix [[tn, fp], [fn, tp]] of pixel counts below 2^48");
    };
    if (!j.is_array() || j.size() != 2) throw bad();
    for (const auto& row : j) {
        if (!row.is_array() || row.size() != 2) throw bad();
        for (const auto& v : row)
            if (!v.is_number_unsigned() || v.get<uint64_t>() >= kMaxCount) throw bad();
    }
    Confusion c;
    c.tn = j[0][0].get<uint64_t>();
    c.fp = j[0][1].get<uint64_t>();
    c.fn = j[1][0].get<uint64_t>();
    c.tp = j[1][1].get<uint64_t>();
    return c;
}

Json paper_row_json(const std::optional<PaperRow>& row, const std::string& label) {
    if (!row) return nullptr;
    return {{"label", label},
            {"unit", "percent"},
            {"accuracy", row->accuracy},
            {"precision", row->precision},
            {"recall", row->recall},
            {"f_score", row->f_score},
            {"iou", row->iou}};
}

void paper_row_from_json(const Json& j, const std::string& where, std::optional<PaperRow>& row, std::string& label) {
    row.reset();
    label.clear();
    if (j.is_null()) return;
    label = get_field<std::string>(j, "label", where);
    row = PaperRow{get_field<double>(j, "accuracy", where), get_field<double>(j, "precision", where),
                   get_field<double>(j, "recall", where), get_field<double>(j, "f_score", where),
                   get_field<double>(j, "iou", where)};
}

FrameShard shard_from_json(const Json& j, const std::string& where) {
    const FrameShard f{get_field<int>(j, "index", where), get_field<int>(j, "count", where)};
    if (f.count < 1 || f.index < 0 || f.index >= f.count)
        throw Error(where + ": shard " + shard_str(f) + " is not an index 0..count-1 of count shards");
    return f;
}

Json identity_json(const RunIdentity& id) {
    Json j;
    j["model"] = id.model;
    j["weights_sha256"] = id.weights_sha256.empty() ? Json(nullptr) : Json(id.weights_sha256);
    j["size"] = Json::array({id.width, id.height});
    j["protocol"] = id.protocol;
    j["split"] = id.split;
    j["frames_total"] = id.frames_total;
    j["options"] = id.options;
    return j;
}

RunIdentity identity_from_json(const Json& j, const std::string& source) {
    const std::string where = source + " (identity)";
    RunIdentity id;
    id.model = get_field<std::string>(j, "model", where);
    const Json& w = field(j, "weights_sha256", where);
    if (!w.is_null()) id.weights_sha256 = get_field<std::string>(j, "weights_sha256", where);
    const Json& size = field(j, "size", where);
    if (!size.is_array() || size.size() != 2 || !size[0].is_number_integer() || !size[1].is_number_integer())
        throw Error(where + ": \"size\" must be [width, height]");
    id.width = integer_value<int>(size[0], where + ": the width in \"size\"");
    id.height = integer_value<int>(size[1], where + ": the height in \"size\"");
    id.protocol = get_field<std::string>(j, "protocol", where);
    id.split = get_field<std::string>(j, "split", where);
    id.frames_total = get_field<size_t>(j, "frames_total", where);
    id.options = field(j, "options", where);
    return id;
}

void require_same_identity(const RunIdentity& a, const std::string& a_source, const RunIdentity& b,
                           const std::string& b_source, const std::string& what) {
    const Json ja = identity_json(a), jb = identity_json(b);
    for (const auto& [key, value] : ja.items()) {
        if (value == jb.at(key)) continue;
        throw Error(what + ": the runs differ in " + key + ": " + value.dump() + " (" + a_source + ") vs " +
                    jb.at(key).dump() + " (" + b_source + ")");
    }
}

void EvalSummary::add(const FrameResult& r) {
    if (!r.skipped.empty()) {
        skipped.push_back({r.sequence, r.frame, r.skipped});
        return;
    }
    const Confusion& c = identity.protocol == "full" ? *r.full : *r.official;
    total += c;
    per_sequence[r.sequence] += c;
    per_sequence_frames[r.sequence]++;
    ++scored;
}

double EvalSummary::frames_per_second() const {
    return seconds > 0 ? static_cast<double>(scored_this_run) / seconds : 0.0;
}

void print_eval_table(const EvalSummary& s, const char* command) {
    const Metrics m = compute_metrics(s.total);
    std::printf("\noffnet %s: %s, protocol %s, %zu frame(s) scored, %zu skipped", command, s.model_name.c_str(),
                s.identity.protocol.c_str(), s.scored, s.skipped.size());
    if (!s.sources.empty()) {
        std::printf(", from %zu report(s)", s.sources.size());
        if (!s.shards.empty() && s.shards[0].count > 1) {
            std::printf(" (shards");
            for (const auto& sh : s.shards) std::printf(" %s", shard_str(sh).c_str());
            std::printf(")");
        }
        // Records carry no timing: a rate of 0.00 would read as a measurement.
        if (s.seconds > 0)
            std::printf(", %.2f frames/s per worker\n", s.frames_per_second());
        else
            std::printf(" (no timing in the inputs)\n");
    } else {
        if (s.shards.size() == 1 && s.shards[0].count > 1) std::printf(", shard %s", shard_str(s.shards[0]).c_str());
        if (s.scored_this_run != s.scored)
            std::printf(" (%zu from the records, %zu now)", s.scored - s.scored_this_run, s.scored_this_run);
        // A run that scored nothing now (all from the records, or all skipped) has no rate.
        if (s.scored_this_run > 0 && s.seconds > 0)
            std::printf(", %.2f frames/s on %s\n", s.frames_per_second(), s.device.c_str());
        else
            std::printf(", on %s (no frame ran now: no rate)\n", s.device.c_str());
    }
    if (!s.missing_shards.empty()) {
        std::printf("  INCOMPLETE: shard(s)");
        for (int i : s.missing_shards) std::printf(" %d", i);
        std::printf(" of %d not merged\n", s.shards.empty() ? 0 : s.shards[0].count);
    }
    std::printf("  %-22s %8s %9s %7s %8s %7s\n", "", "accuracy", "precision", "recall", "F-score", "IoU");
    print_row("this run", m);
    if (s.paper_row) {
        const PaperRow& r = *s.paper_row;
        std::printf("  %-22s %8.2f %9.2f %7.2f %8.2f %7.2f\n", s.paper_label.c_str(), r.accuracy, r.precision, r.recall,
                    r.f_score, r.iou);
    } else if (s.identity.model != "geometric") {
        std::printf("  (no row of the ORFD paper for %s)\n", s.model_name.c_str());
    }
    if (s.per_sequence.size() > 1 || (s.per_sequence.size() == 1 && !s.per_sequence.begin()->first.empty()))
        for (const auto& [seq, c] : s.per_sequence) print_row("  " + seq, compute_metrics(c));
    std::printf("  confusion (pixels; rows ground truth, columns prediction; 1 = traversable):\n");
    std::printf("               pred 0        pred 1\n  gt 0  %12llu  %12llu\n  gt 1  %12llu  %12llu\n",
                (unsigned long long)s.total.tn, (unsigned long long)s.total.fp, (unsigned long long)s.total.fn,
                (unsigned long long)s.total.tp);
}

Json eval_report_json(const EvalSummary& s) {
    Json j;
    j["schema"] = kSchema;
    j["tool"] = tool_json();
    j["model"] = s.identity.model;
    j["model_name"] = s.model_name;
    j["protocol"] = s.identity.protocol;
    j["identity"] = identity_json(s.identity);
    Json shards = Json::array();
    for (const auto& sh : s.shards) shards.push_back({{"index", sh.index}, {"count", sh.count}});
    j["shards"] = shards;
    j["complete"] = s.missing_shards.empty();
    j["missing_shards"] = s.missing_shards;
    j["metrics_unit"] = "fraction of pixels (0 to 1) of the traversable class";
    put_metrics(j, compute_metrics(s.total));
    j["confusion"] = confusion_json(s.total);
    j["confusion_layout"] = "[[tn, fp], [fn, tp]]: rows ground truth, columns prediction, pixel counts";
    j["frames"] = s.scored;
    j["skipped"] = s.skipped.size();
    j["frames_scored_now"] = s.scored_this_run;
    j["seconds"] = s.seconds;
    j["frames_per_second"] = s.frames_per_second();
    Json seqs = Json::object();
    for (const auto& [seq, c] : s.per_sequence) {
        Json q;
        put_metrics(q, compute_metrics(c));
        q["confusion"] = confusion_json(c);
        q["frames"] = s.per_sequence_frames.at(seq);
        seqs[seq] = q;
    }
    j["sequences"] = seqs;
    Json skipped = Json::array();
    for (const auto& k : s.skipped)
        skipped.push_back({{"sequence", k.sequence}, {"frame", k.frame}, {"reason", k.reason}});
    j["skipped_frames"] = skipped;
    j["paper_row"] = paper_row_json(s.paper_row, s.paper_label);
    j["device"] = s.device;
    j["sources"] = s.sources;
    j["info"] = s.info;
    return j;
}

EvalSummary summary_from_report(const Json& j, const std::string& source) {
    const std::string schema = get_field<std::string>(j, "schema", source);
    if (schema != kSchema)
        throw Error(source + ": report schema " + schema + ", expected " + kSchema + " (rerun eval with this tool)");
    EvalSummary s;
    s.identity = identity_from_json(field(j, "identity", source), source);
    s.model_name = get_field<std::string>(j, "model_name", source);
    for (const auto& sh : field(j, "shards", source)) s.shards.push_back(shard_from_json(sh, source + " (shards)"));
    if (!get_field<bool>(j, "complete", source))
        throw Error(source + ": an incomplete merge (shards missing): merge the shards' own reports instead");
    s.total = confusion_from_json(field(j, "confusion", source), source + " (confusion)");
    s.scored = get_field<size_t>(j, "frames", source);
    s.scored_this_run = get_field<size_t>(j, "frames_scored_now", source);
    s.seconds = get_field<double>(j, "seconds", source);
    for (const auto& [seq, q] : field(j, "sequences", source).items()) {
        const std::string where = source + " (sequence " + seq + ")";
        s.per_sequence[seq] = confusion_from_json(field(q, "confusion", where), where);
        s.per_sequence_frames[seq] = get_field<size_t>(q, "frames", where);
    }
    for (const auto& k : field(j, "skipped_frames", source))
        s.skipped.push_back({get_field<std::string>(k, "sequence", source + " (skipped_frames)"),
                             get_field<std::string>(k, "frame", source + " (skipped_frames)"),
                             get_field<std::string>(k, "reason", source + " (skipped_frames)")});
    if (s.skipped.size() != get_field<size_t>(j, "skipped", source))
        throw Error(source + ": \"skipped\" does not match the length of \"skipped_frames\"");
    paper_row_from_json(field(j, "paper_row", source), source + " (paper_row)", s.paper_row, s.paper_label);
    s.device = get_field<std::string>(j, "device", source);
    s.info = field(j, "info", source);
    // The per-sequence counts must add up to the total: a hand-edited or damaged report would
    // otherwise merge into a wrong answer.
    Confusion sum;
    size_t frames = 0;
    for (const auto& [seq, c] : s.per_sequence) {
        sum += c;
        frames += s.per_sequence_frames[seq];
    }
    if (sum != s.total || frames != s.scored)
        throw Error(source + ": the sequences' confusion matrices or frame counts do not add up to the total");
    return s;
}

}  // namespace offnet::cli
