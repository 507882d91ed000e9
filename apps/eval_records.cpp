#include "eval_records.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet::cli {
namespace {

constexpr const char* kRecordSchema = "offnet-records/1";

std::string at_line(const std::string& path, size_t line) { return path + " line " + std::to_string(line); }

std::string text_field(const Json& j, const char* name, const std::string& where) {
    if (!j.contains(name) || !j.at(name).is_string()) throw Error(where + ": expected a string field \"" + name + "\"");
    return j.at(name).get<std::string>();
}

RecordRun run_from_json(const Json& j, const std::string& where) {
    if (text_field(j, "schema", where) != kRecordSchema)
        throw Error(where + ": record schema " + j.at("schema").dump() + ", expected " + kRecordSchema);
    RecordRun r;
    if (!j.contains("identity")) throw Error(where + ": no \"identity\"");
    r.identity = identity_from_json(j.at("identity"), where);
    if (!j.contains("shard") || !j.at("shard").is_object()) throw Error(where + ": no \"shard\"");
    r.shard = shard_from_json(j.at("shard"), where + " (shard)");
    r.model_name = text_field(j, "model_name", where);
    r.device = text_field(j, "device", where);
    if (j.contains("paper_row"))
        paper_row_from_json(j.at("paper_row"), where + " (paper_row)", r.paper_row, r.paper_label);
    r.info = j.value("info", Json::object());
    return r;
}

FrameResult frame_from_json(const Json& j, const std::string& where) {
    FrameResult f;
    if (j.contains("split")) f.split = text_field(j, "split", where);
    f.sequence = text_field(j, "sequence", where);
    f.frame = text_field(j, "frame", where);
    if (j.contains("skipped")) {
        f.skipped = text_field(j, "skipped", where);
        if (f.skipped.empty()) throw Error(where + ": an empty skip reason");
        return f;
    }
    if (!j.contains("official") || !j.contains("full"))
        throw Error(where + ": a frame record holds \"official\" and \"full\" counts, or \"skipped\"");
    f.official = confusion_from_json(j.at("official"), where + " (official)");
    f.full = confusion_from_json(j.at("full"), where + " (full)");
    return f;
}

}  // namespace

Json run_header(const RecordRun& run) {
    Json j;
    j["record"] = "run";
    j["schema"] = kRecordSchema;
    j["identity"] = identity_json(run.identity);
    j["shard"] = {{"index", run.shard.index}, {"count", run.shard.count}};
    j["model_name"] = run.model_name;
    j["paper_row"] = paper_row_json(run.paper_row, run.paper_label);
    j["device"] = run.device;
    j["info"] = run.info;
    return j;
}

Json frame_record(const FrameResult& r) {
    Json j;
    j["record"] = "frame";
    if (!r.split.empty()) j["split"] = r.split;
    j["sequence"] = r.sequence;
    j["frame"] = r.frame;
    if (!r.skipped.empty()) {
        j["skipped"] = r.skipped;
    } else {
        j["official"] = confusion_json(*r.official);
        j["full"] = confusion_json(*r.full);
    }
    return j;
}

RecordFile read_records(const std::string& path) {
    require_input_file(path, "records file");
    std::ifstream in(path, std::ios::binary);
    std::stringstream buf;
    buf << in.rdbuf();
    if (in.bad()) throw Error("records file " + path + ": read error");
    const std::string text = buf.str();
    RecordFile rf;
    rf.path = path;
    std::set<std::string> seen;
    size_t pos = 0, line = 0;
    while (pos < text.size()) {
        ++line;
        const size_t nl = text.find('\n', pos);
        if (nl == std::string::npos) {
            // A line without its newline: the write that a kill cut short (every record is
            // written whole with its newline).
            rf.truncated_tail = true;
            break;
        }
        const std::string body = text.substr(pos, nl - pos);
        pos = nl + 1;
        rf.complete_bytes = pos;
        if (body.find_first_not_of(" \t\r") == std::string::npos) continue;
        const std::string where = at_line(path, line);
        const Json j = parse_json(body, where);
        if (!j.is_object()) throw Error(where + ": expected a JSON object per line");
        const std::string kind = text_field(j, "record", where);
        if (kind == "run") {
            RecordRun r = run_from_json(j, where);
            r.line = line;
            if (!rf.runs.empty()) {
                const RecordRun& first = rf.runs.front();
                require_same_identity(first.identity, at_line(path, first.line), r.identity, where,
                                      "records file " + path);
                if (first.shard.index != r.shard.index || first.shard.count != r.shard.count)
                    throw Error("records file " + path + ": line " + std::to_string(first.line) + " is shard " +
                                std::to_string(first.shard.index) + "/" + std::to_string(first.shard.count) +
                                ", line " + std::to_string(line) + " shard " + std::to_string(r.shard.index) + "/" +
                                std::to_string(r.shard.count));
            }
            rf.runs.push_back(std::move(r));
        } else if (kind == "frame") {
            if (rf.runs.empty()) throw Error(where + ": a frame record before the run's header line");
            FrameResult f = frame_from_json(j, where);
            if (!seen.insert(f.key()).second) throw Error(where + ": frame " + f.key() + " is recorded twice");
            rf.frames.push_back(std::move(f));
        } else {
            throw Error(where + ": unknown record kind \"" + kind + "\" (expected run or frame)");
        }
    }
    return rf;
}

RecordWriter::RecordWriter(const std::string& path, uint64_t keep_bytes) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0)
        throw WriteError("records file " + path + ": cannot open for appending (" + std::strerror(errno) + ")");
    const off_t size = ::lseek(fd_, 0, SEEK_END);
    if (size > static_cast<off_t>(keep_bytes) && ::ftruncate(fd_, static_cast<off_t>(keep_bytes)) != 0) {
        const int e = errno;
        ::close(fd_);
        throw WriteError("records file " + path + ": cannot cut its torn last line (" + std::strerror(e) + ")");
    }
}

RecordWriter::~RecordWriter() {
    if (fd_ >= 0) ::close(fd_);
}

void RecordWriter::append(const Json& line) {
    const std::string text = line.dump() + "\n";
    size_t done = 0;
    while (done < text.size()) {
        const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0)
            throw WriteError("records file " + path_ + ": write failed (" + std::strerror(errno) +
                             (errno == ENOSPC ? ", disk full?" : "") + ")");
        done += static_cast<size_t>(n);
    }
    // Durable before the next frame: a crash of the machine, not only of the process, keeps it.
    if (::fdatasync(fd_) != 0 && errno != EINVAL && errno != EROFS)
        throw WriteError("records file " + path_ + ": flush to disk failed (" + std::strerror(errno) + ")");
}

}  // namespace offnet::cli
