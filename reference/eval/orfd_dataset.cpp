// ORFD folder walker: split -> sequences -> frames (timestamps), with each frame's file paths and
// the required ones that are missing.
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <system_error>

#include "offnet/error.hpp"
#include "offnet/orfd_dataset.hpp"

namespace fs = std::filesystem;

namespace offnet {
namespace {

struct PartLayout {
    OrfdPart part;
    const char* folder;
    const char* suffix;  // file name = <ts> + suffix
};
constexpr PartLayout kParts[] = {
    {kOrfdImage, "image_data", ".png"},
    {kOrfdDenseDepth, "dense_depth", ".png"},
    {kOrfdSparseDepth, "sparse_depth", ".png"},
    {kOrfdLidar, "lidar_data", ".bin"},
    {kOrfdCalib, "calib", ".txt"},
    {kOrfdGt, "gt_image", "_fillcolor.png"},
};
constexpr const char* kSplits[] = {"training", "validation", "testing"};

bool is_dir(const fs::path& p) {
    std::error_code ec;
    return fs::is_directory(p, ec);
}
bool is_file(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

bool is_sequence_dir(const fs::path& p) {
    for (const auto& part : kParts)
        if (is_dir(p / part.folder)) return true;
    return false;
}

bool all_digits(const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Timestamps sort numerically when both are digit strings (shorter = smaller), else by text.
bool timestamp_less(const std::string& a, const std::string& b) {
    if (all_digits(a) && all_digits(b) && a.size() != b.size()) return a.size() < b.size();
    return a < b;
}

std::vector<fs::path> sorted_entries(const fs::path& dir, bool dirs) {
    std::vector<fs::path> out;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const bool d = is_dir(it->path());
        if (d == dirs && (dirs || is_file(it->path()))) out.push_back(it->path());
    }
    require(!ec, "ORFD folder " + dir.string() + ": cannot list (" + ec.message() + ")");
    std::sort(out.begin(), out.end());
    return out;
}

// Frames of one sequence folder, in timestamp order.
std::vector<OrfdFrame> sequence_frames(const fs::path& seq, const std::string& split, unsigned required) {
    std::vector<std::string> stamps;
    for (const auto& part : kParts) {
        const fs::path dir = seq / part.folder;
        if (!is_dir(dir)) continue;
        const std::string suffix = part.suffix;
        for (const auto& f : sorted_entries(dir, false)) {
            const std::string name = f.filename().string();
            if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
                continue;  // foreign file (e.g. a .jpg or a README)
            std::string ts = name.substr(0, name.size() - suffix.size());
            // gt_image/<ts>_fillcolor.png also ends in ".png"; image folders never hold it.
            if (part.part != kOrfdGt && ts.find("_fillcolor") != std::string::npos) continue;
            stamps.push_back(std::move(ts));
        }
    }
    std::sort(stamps.begin(), stamps.end(), timestamp_less);
    stamps.erase(std::unique(stamps.begin(), stamps.end()), stamps.end());

    std::vector<OrfdFrame> frames;
    for (const auto& ts : stamps) {
        OrfdFrame f;
        f.split = split;
        f.sequence = seq.filename().string();
        f.timestamp = ts;
        std::string* slots[] = {&f.image, &f.dense_depth, &f.sparse_depth, &f.lidar, &f.calib, &f.gt};
        for (size_t i = 0; i < std::size(kParts); ++i) {
            *slots[i] = (seq / kParts[i].folder / (ts + kParts[i].suffix)).string();
            if ((required & kParts[i].part) && !is_file(*slots[i])) f.missing.push_back(*slots[i]);
        }
        frames.push_back(std::move(f));
    }
    return frames;
}

}  // namespace

std::vector<OrfdFrame> list_orfd_frames(const std::string& path, const std::string& split, unsigned required) {
    const fs::path root(path);
    require(fs::exists(root), "ORFD dataset " + path + ": no such folder");
    require(is_dir(root), "ORFD dataset " + path + ": is a file, expected a folder (an ORFD root or a sequence)");
    // A sequence folder: the split argument does not apply.
    if (is_sequence_dir(root)) {
        // A trailing slash leaves filename() empty; normalise so the sequence gets its name.
        const fs::path seq = root.filename().empty() ? root.parent_path() : root;
        std::vector<OrfdFrame> frames = sequence_frames(seq, "", required);
        require(!frames.empty(), "ORFD sequence " + path +
                                     ": no frames (no <timestamp> files in "
                                     "image_data/, dense_depth/, calib/, gt_image/ ...)");
        return frames;
    }
    require(std::find(std::begin(kSplits), std::end(kSplits), split) != std::end(kSplits),
            "ORFD dataset " + path + ": unknown split '" + split + "' (expected training, validation or testing)");
    const fs::path split_dir = root / split;
    require(is_dir(split_dir), "ORFD dataset " + path + ": no split folder " + split_dir.string() + " (expected ROOT/" +
                                   split + "/<sequence>/image_data/..., or a sequence folder)");
    std::vector<OrfdFrame> frames;
    size_t sequences = 0;
    for (const auto& seq : sorted_entries(split_dir, true)) {
        if (!is_sequence_dir(seq)) continue;
        ++sequences;
        auto f = sequence_frames(seq, split, required);
        frames.insert(frames.end(), std::make_move_iterator(f.begin()), std::make_move_iterator(f.end()));
    }
    require(sequences > 0,
            "ORFD split " + split_dir.string() + ": empty (no <sequence>/ folder with image_data/, dense_depth/ ...)");
    require(!frames.empty(), "ORFD split " + split_dir.string() + ": " + std::to_string(sequences) +
                                 " sequence folder(s) but no frames");
    return frames;
}

OrfdFrame orfd_frame_of_file(const std::string& path, const unsigned required) {
    const fs::path file(path);
    const std::string folder = file.parent_path().filename().string();
    const std::string name = file.filename().string();
    const PartLayout* part = nullptr;
    for (const auto& p : kParts)
        if (folder == p.folder) part = &p;
    if (!part) {
        std::string folders;
        for (const auto& p : kParts) folders += std::string(folders.empty() ? "" : ", ") + p.folder;
        throw InvalidArgument("frame " + path + ": expected a file in one of a sequence's folders (" + folders +
                              "), found it in '" + folder + "'");
    }
    const std::string suffix = part->suffix;
    if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
        throw InvalidArgument("frame " + path + ": a file of " + folder + "/ is named <timestamp>" + suffix);
    const fs::path seq = file.parent_path().parent_path();
    const std::string parent = seq.parent_path().filename().string();
    const bool in_split = std::find(std::begin(kSplits), std::end(kSplits), parent) != std::end(kSplits);
    OrfdFrame f;
    f.split = in_split ? parent : "";
    f.sequence = seq.filename().string();
    f.timestamp = name.substr(0, name.size() - suffix.size());
    std::string* slots[] = {&f.image, &f.dense_depth, &f.sparse_depth, &f.lidar, &f.calib, &f.gt};
    for (size_t i = 0; i < std::size(kParts); ++i) {
        *slots[i] = (seq / kParts[i].folder / (f.timestamp + kParts[i].suffix)).string();
        if ((required & kParts[i].part) && !is_file(*slots[i])) f.missing.push_back(*slots[i]);
    }
    return f;
}

FrameShard parse_frame_shard(const std::string& text) {
    const auto bad = [&] {
        return InvalidArgument("shard '" + text + "': expected I/N, the 0-based index I of N shards (0 <= I < N)");
    };
    const size_t slash = text.find('/');
    if (slash == std::string::npos || slash == 0 || slash + 1 == text.size()) throw bad();
    const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
    if (!all_digits(a) || !all_digits(b) || a.size() > 7 || b.size() > 7) throw bad();
    FrameShard s{std::stoi(a), std::stoi(b)};
    if (s.count < 1 || s.count > 1000000 || s.index >= s.count) throw bad();
    return s;
}

std::pair<size_t, size_t> shard_range(const size_t total, const FrameShard& shard) {
    if (shard.count < 1 || shard.index < 0 || shard.index >= shard.count)
        throw InvalidArgument("shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count) +
                              ": expected 0 <= index < count");
    // 128-bit-safe for any realistic T: total * count stays far below 2^64.
    const auto edge = [&](uint64_t i) { return static_cast<size_t>(uint64_t(total) * i / uint64_t(shard.count)); };
    return {edge(shard.index), edge(shard.index + 1)};
}

std::vector<OrfdFrame> incomplete_frames(const std::vector<OrfdFrame>& frames) {
    std::vector<OrfdFrame> out;
    for (const auto& f : frames)
        if (!f.complete()) out.push_back(f);
    return out;
}

void require_complete(const std::vector<OrfdFrame>& frames) {
    const std::vector<OrfdFrame> bad = incomplete_frames(frames);
    if (bad.empty()) return;
    std::string msg =
        std::to_string(bad.size()) + " of " + std::to_string(frames.size()) + " ORFD frame(s) have missing files:";
    size_t listed = 0;
    for (const auto& f : bad)
        for (const auto& m : f.missing) {
            if (listed++ < 5) msg += " " + m;
        }
    if (listed > 5) msg += " ... (" + std::to_string(listed) + " missing files in all)";
    throw Error(msg);
}

}  // namespace offnet
