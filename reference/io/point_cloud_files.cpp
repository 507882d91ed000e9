// Point clouds as ROS and PCL tools write them: PCD (ascii, binary, binary_compressed) and PLY
// (ascii, binary_little_endian). Only the x, y, z fields are read (float32 or float64); every
// other field is skipped by its declared size. Every count and size in a header is checked
// against the bytes the file really holds before anything is allocated from it.
#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"

namespace offnet {
namespace {

constexpr size_t kMaxHeaderBytes = 64 * 1024;
constexpr size_t kMaxFields = 256;
constexpr uint64_t kMaxPoints = uint64_t(1) << 28;  // 268M points: far past any scan
constexpr uint64_t kMaxInflation = 64;              // binary_compressed: uncompressed / compressed
constexpr uint64_t kMaxInflatedBytes = uint64_t(256) << 20;

std::string read_whole(const std::string& path, const std::string& what) {
    require_input_file(path, what);
    std::ifstream in(path, std::ios::binary);
    require(static_cast<bool>(in), what + " " + path + ": cannot open");
    std::stringstream s;
    s << in.rdbuf();
    require(!in.bad(), what + " " + path + ": read failed");
    return s.str();
}

// Splits a header line into words (spaces and tabs).
std::vector<std::string> words_of(const std::string& line) {
    std::vector<std::string> w;
    std::istringstream in(line);
    for (std::string t; in >> t;) w.push_back(t);
    return w;
}

// A whole, non-negative decimal number of a header, or an Error naming the key.
uint64_t header_count(const std::string& text, const std::string& where) {
    require(!text.empty() && text.size() <= 12 && text.find_first_not_of("0123456789") == std::string::npos,
            where + ": '" + text + "' is not a whole number");
    return std::stoull(text);
}

// One field of a record: where it sits, how wide it is, and whether it is x, y or z.
struct Field {
    std::string name;
    size_t offset = 0;  // bytes into the record (binary) or word index (ascii)
    size_t size = 0;    // bytes of one value
    size_t count = 1;   // values
    char type = 'F';    // F float, I signed, U unsigned
};

// Reads x, y, z of one record at `p` (binary, little-endian like the x86/ARM hosts writing them).
double read_value(const unsigned char* p, const Field& f) {
    if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
    }
    double v;
    std::memcpy(&v, p, 8);
    return v;
}

// The x, y, z fields of a record, each float32 or float64; an Error naming the file otherwise.
std::array<const Field*, 3> xyz_fields(const std::vector<Field>& fields, const std::string& where) {
    std::array<const Field*, 3> xyz{};
    const char* names[3] = {"x", "y", "z"};
    for (int k = 0; k < 3; ++k) {
        for (const auto& f : fields)
            if (f.name == names[k]) xyz[k] = &f;
        require(xyz[k] != nullptr, where + ": no field '" + names[k] + "' (x, y and z are required)");
        require(xyz[k]->type == 'F' && (xyz[k]->size == 4 || xyz[k]->size == 8) && xyz[k]->count == 1,
                where + ": field '" + names[k] + "' must be one float32 or float64 value");
    }
    return xyz;
}

// The finite points of `count` x, y, z triples (NaN points: an organised cloud's no-returns).
PointCloud cloud_from(std::vector<float> xyz, const std::string& where) {
    const size_t n = xyz.size() / 3;
    return point_cloud_from_records(xyz.data(), n, 3, where);
}

// LZF (the compression of PCD's binary_compressed): a control byte below 32 starts a run of
// control + 1 literal bytes; otherwise it is a back-reference of length (control >> 5) + 2 (7 in
// the top bits: a length byte follows, added) at distance ((control & 31) << 8) + next byte + 1.
std::vector<unsigned char> lzf_decompress(const unsigned char* in, size_t in_size, size_t out_size,
                                          const std::string& where) {
    std::vector<unsigned char> out;
    out.reserve(out_size);
    size_t i = 0;
    while (i < in_size) {
        const unsigned ctrl = in[i++];
        if (ctrl < 32) {
            const size_t run = ctrl + 1;
            require(i + run <= in_size, where + ": compressed data ends inside a literal run");
            require(out.size() + run <= out_size, where + ": compressed data expands past its declared size");
            out.insert(out.end(), in + i, in + i + run);
            i += run;
            continue;
        }
        size_t len = ctrl >> 5;
        if (len == 7) {
            require(i < in_size, where + ": compressed data ends inside a back-reference");
            len += in[i++];
        }
        len += 2;
        require(i < in_size, where + ": compressed data ends inside a back-reference");
        const size_t distance = ((ctrl & 31u) << 8) + in[i++] + 1;
        require(distance <= out.size(), where + ": a back-reference reaches before the start of the data");
        require(out.size() + len <= out_size, where + ": compressed data expands past its declared size");
        // Byte by byte: a reference may overlap the bytes it produces (a repeated pattern).
        size_t from = out.size() - distance;
        for (size_t k = 0; k < len; ++k) out.push_back(out[from + k]);
    }
    require(out.size() == out_size, where + ": compressed data gives " + std::to_string(out.size()) +
                                        " bytes, its header says " + std::to_string(out_size));
    return out;
}

}  // namespace

PointCloud read_pcd(const std::string& path) {
    const std::string where = "PCD cloud " + path;
    const std::string file = read_whole(path, "PCD cloud");
    // The header: lines up to and including DATA.
    std::vector<Field> fields;
    std::vector<size_t> sizes, counts;
    std::vector<char> types;
    std::vector<std::string> names;
    uint64_t width = 0, height = 0, points = 0;
    bool have_points = false;
    std::string data_kind;
    std::set<std::string> header_keys;
    size_t pos = 0;
    while (data_kind.empty()) {
        require(pos < file.size() && pos < kMaxHeaderBytes, where + ": no DATA line in the first 64 KiB (not a PCD?)");
        size_t nl = file.find('\n', pos);
        require(nl != std::string::npos, where + ": the header ends before its DATA line");
        std::string line = file.substr(pos, nl - pos);
        pos = nl + 1;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const size_t hash = line.find('#');
        if (hash != std::string::npos) line.erase(hash);
        const std::vector<std::string> w = words_of(line);
        if (w.empty()) continue;
        const std::string& key = w[0];
        const std::vector<std::string> rest(w.begin() + 1, w.end());
        require(rest.size() <= kMaxFields, where + ": " + key + " lists more than 256 values");
        // A header line twice (two FIELDS, two DATA): which one the writer meant is unknown.
        require(header_keys.insert(key).second, where + ": header line " + printable(key) + " appears twice");
        if (key == "VERSION" || key == "VIEWPOINT") {
            // Informational: the version does not change the layout; the viewpoint is not used.
        } else if (key == "FIELDS") {
            names = rest;
            const std::set<std::string> unique(names.begin(), names.end());
            require(unique.size() == names.size(), where + ": FIELDS names a field twice ('" + printable(line) +
                                                       "'); which copy is x cannot be known");
        } else if (key == "SIZE") {
            for (const auto& s : rest) sizes.push_back(header_count(s, where + " SIZE"));
        } else if (key == "TYPE") {
            for (const auto& t : rest) {
                require(t == "F" || t == "I" || t == "U", where + ": TYPE '" + t + "' (expected F, I or U)");
                types.push_back(t[0]);
            }
        } else if (key == "COUNT") {
            for (const auto& c : rest) counts.push_back(header_count(c, where + " COUNT"));
        } else if (key == "WIDTH" && rest.size() == 1) {
            width = header_count(rest[0], where + " WIDTH");
        } else if (key == "HEIGHT" && rest.size() == 1) {
            height = header_count(rest[0], where + " HEIGHT");
        } else if (key == "POINTS" && rest.size() == 1) {
            points = header_count(rest[0], where + " POINTS");
            have_points = true;
        } else if (key == "DATA" && rest.size() == 1) {
            data_kind = rest[0];
            require(data_kind == "ascii" || data_kind == "binary" || data_kind == "binary_compressed",
                    where + ": DATA " + data_kind + " (expected ascii, binary or binary_compressed)");
        } else {
            throw Error(where + ": unknown or malformed header line '" + line + "'");
        }
    }
    require(!names.empty(), where + ": no FIELDS line");
    if (counts.empty()) counts.assign(names.size(), 1);  // COUNT is optional (1 each)
    require(sizes.size() == names.size() && types.size() == names.size() && counts.size() == names.size(),
            where + ": FIELDS, SIZE, TYPE and COUNT list different numbers of values");
    require(width <= kMaxPoints && height <= kMaxPoints, where + ": WIDTH or HEIGHT is more than any scan holds");
    if (!have_points) points = width * (height ? height : 1);
    require(width * std::max<uint64_t>(height, 1) == points || height == 0,
            where + ": WIDTH x HEIGHT = " + std::to_string(width * height) + " but POINTS = " + std::to_string(points));
    require(points > 0, where + ": POINTS 0 (no points)");
    require(points <= kMaxPoints, where + ": POINTS " + std::to_string(points) + " is more than any scan holds");
    size_t record = 0;
    for (size_t i = 0; i < names.size(); ++i) {
        require(sizes[i] == 1 || sizes[i] == 2 || sizes[i] == 4 || sizes[i] == 8,
                where + ": field '" + names[i] + "' has SIZE " + std::to_string(sizes[i]) + " (expected 1, 2, 4 or 8)");
        require(counts[i] >= 1 && counts[i] <= 4096,
                where + ": field '" + names[i] + "' has COUNT " + std::to_string(counts[i]) + " (expected 1 to 4096)");
        Field f{names[i], record, sizes[i], counts[i], types[i]};
        fields.push_back(f);
        record += sizes[i] * counts[i];
    }
    const auto xyz = xyz_fields(fields, where);
    std::vector<float> out;
    if (data_kind == "ascii") {
        // Words, not bytes: a field's word index is the sum of the counts before it.
        std::vector<size_t> word_of(fields.size());
        size_t words = 0;
        for (size_t i = 0; i < fields.size(); ++i) {
            word_of[i] = words;
            words += fields[i].count;
        }
        const size_t x_word[3] = {word_of[xyz[0] - fields.data()], word_of[xyz[1] - fields.data()],
                                  word_of[xyz[2] - fields.data()]};
        // At least two bytes (a digit and a separator) per value: a count beyond that is a lie.
        require(points <= (file.size() - pos) / (2 * words) + 1,
                where + ": POINTS " + std::to_string(points) + " cannot fit in the file's " +
                    std::to_string(file.size() - pos) + " bytes of data");
        out.reserve(static_cast<size_t>(points) * 3);
        std::istringstream body(file.substr(pos));
        std::string line;
        uint64_t n = 0;
        while (n < points && std::getline(body, line)) {
            if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
            const std::vector<std::string> w = words_of(line);
            require(w.size() == words, where + ": point " + std::to_string(n) + " has " + std::to_string(w.size()) +
                                           " values, the header declares " + std::to_string(words));
            for (size_t k : x_word) {
                const std::string& t = w[k];
                char* end = nullptr;
                const double v = std::strtod(t.c_str(), &end);
                require(end && *end == '\0', where + ": point " + std::to_string(n) + ": '" + t + "' is not a number");
                out.push_back(static_cast<float>(v));
            }
            ++n;
        }
        require(n == points, where + ": " + std::to_string(n) + " point lines, POINTS says " + std::to_string(points));
        return cloud_from(std::move(out), where);
    }
    const auto* body = reinterpret_cast<const unsigned char*>(file.data()) + pos;
    const size_t body_size = file.size() - pos;
    const uint64_t data_bytes = points * record;
    if (data_kind == "binary") {
        require(body_size >= data_bytes, where + ": " + std::to_string(points) + " points of " +
                                             std::to_string(record) + " bytes need " + std::to_string(data_bytes) +
                                             " bytes, the file holds " + std::to_string(body_size) + " (truncated?)");
        out.reserve(static_cast<size_t>(points) * 3);
        for (uint64_t i = 0; i < points; ++i)
            for (const Field* f : xyz) out.push_back(static_cast<float>(read_value(body + i * record + f->offset, *f)));
        return cloud_from(std::move(out), where);
    }
    // binary_compressed: two uint32 (compressed, uncompressed size), then LZF data holding the
    // fields one after another (all x, then all y, ...), not records.
    require(body_size >= 8, where + ": binary_compressed data without its two size words");
    uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, body, 4);
    std::memcpy(&uncompressed, body + 4, 4);
    require(uint64_t(compressed) + 8 <= body_size,
            where + ": compressed size " + std::to_string(compressed) + " is past the end of the file (truncated?)");
    require(uncompressed == data_bytes, where + ": uncompressed size " + std::to_string(uncompressed) + ", but " +
                                            std::to_string(points) + " points of " + std::to_string(record) +
                                            " bytes are " + std::to_string(data_bytes));
    // LZF expands at most 264 bytes per 2 read: a declared size beyond that is a lie. Real scans
    // compress 1.2-10x (float coordinates barely at all); past kMaxInflation, or past
    // kMaxInflatedBytes whatever the ratio, the file is a decompression bomb, not a scan.
    require(uint64_t(uncompressed) <= uint64_t(compressed) * 132 + 64,
            where + ": uncompressed size " + std::to_string(uncompressed) + " cannot come from " +
                std::to_string(compressed) + " compressed bytes");
    require(uint64_t(uncompressed) <= uint64_t(compressed) * kMaxInflation + 4096 && uncompressed <= kMaxInflatedBytes,
            where + ": " + std::to_string(compressed) + " compressed bytes would inflate to " +
                std::to_string(uncompressed) + " (at most " + std::to_string(kMaxInflation) + "x and " +
                std::to_string(kMaxInflatedBytes >> 20) + " MiB are taken from a scan)");
    const std::vector<unsigned char> soa = lzf_decompress(body + 8, compressed, uncompressed, where);
    // Field i's values start at points * (sum of the record bytes before it).
    out.reserve(static_cast<size_t>(points) * 3);
    for (uint64_t i = 0; i < points; ++i)
        for (const Field* f : xyz)
            out.push_back(static_cast<float>(read_value(soa.data() + points * f->offset + i * f->size, *f)));
    return cloud_from(std::move(out), where);
}

PointCloud read_ply(const std::string& path) {
    const std::string where = "PLY cloud " + path;
    const std::string file = read_whole(path, "PLY cloud");
    size_t pos = 0;
    const auto next_line = [&]() {
        require(pos < file.size() && pos < kMaxHeaderBytes, where + ": no end_header in the first 64 KiB");
        const size_t nl = file.find('\n', pos);
        require(nl != std::string::npos, where + ": the header ends before end_header");
        std::string line = file.substr(pos, nl - pos);
        pos = nl + 1;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        return line;
    };
    require(next_line() == "ply", where + ": does not start with 'ply' (not a PLY file?)");
    struct Element {
        std::string name;
        uint64_t count = 0;
        std::vector<Field> props;
        size_t record = 0;
    };
    std::vector<Element> elements;
    std::string format;
    for (;;) {
        const std::string line = next_line();
        const std::vector<std::string> w = words_of(line);
        if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
        if (w[0] == "end_header") break;
        if (w[0] == "format") {
            require(w.size() == 3, where + ": malformed format line '" + line + "'");
            require(format.empty(), where + ": two format lines");
            format = w[1];
            require(format == "ascii" || format == "binary_little_endian",
                    where + ": format " + format + " (expected ascii or binary_little_endian)");
        } else if (w[0] == "element") {
            require(w.size() == 3, where + ": malformed element line '" + line + "'");
            require(elements.size() < kMaxFields, where + ": more than 256 elements");
            for (const auto& e : elements)
                require(e.name != w[1], where + ": element " + printable(w[1]) + " appears twice");
            elements.push_back({w[1], header_count(w[2], where + " element " + w[1]), {}, 0});
        } else if (w[0] == "property") {
            require(!elements.empty(), where + ": a property before any element");
            Element& e = elements.back();
            require(e.props.size() < kMaxFields, where + ": more than 256 properties in element " + e.name);
            if (w.size() >= 2 && w[1] == "list") {
                // Lists (faces) come after the vertices in every cloud file; a list in the vertex
                // element, or before it, cannot be skipped without parsing it.
                require(e.name != "vertex", where + ": a list property in the vertex element");
                e.props.push_back({w.size() > 4 ? w[4] : "", 0, 0, 0, 'L'});
                continue;
            }
            require(w.size() == 3, where + ": malformed property line '" + line + "'");
            static const std::pair<const char*, std::pair<size_t, char>> kTypes[] = {
                {"char", {1, 'I'}},  {"uchar", {1, 'U'}},  {"short", {2, 'I'}},   {"ushort", {2, 'U'}},
                {"int", {4, 'I'}},   {"uint", {4, 'U'}},   {"float", {4, 'F'}},   {"double", {8, 'F'}},
                {"int8", {1, 'I'}},  {"uint8", {1, 'U'}},  {"int16", {2, 'I'}},   {"uint16", {2, 'U'}},
                {"int32", {4, 'I'}}, {"uint32", {4, 'U'}}, {"float32", {4, 'F'}}, {"float64", {8, 'F'}}};
            const auto* t =
                std::find_if(std::begin(kTypes), std::end(kTypes), [&](const auto& k) { return w[1] == k.first; });
            require(t != std::end(kTypes), where + ": property type '" + w[1] + "' is not a PLY type");
            for (const auto& existing : e.props)
                require(existing.name != w[2],
                        where + ": element " + e.name + " has property " + printable(w[2]) + " twice");
            e.props.push_back({w[2], e.record, t->second.first, 1, t->second.second});
            e.record += t->second.first;
        } else {
            throw Error(where + ": unknown header line '" + line + "'");
        }
    }
    require(!format.empty(), where + ": no format line");
    size_t vertex = elements.size();
    for (size_t i = 0; i < elements.size(); ++i)
        if (elements[i].name == "vertex") vertex = i;
    require(vertex < elements.size(), where + ": no 'element vertex'");
    const Element& v = elements[vertex];
    require(v.count > 0, where + ": element vertex 0 (no points)");
    require(v.count <= kMaxPoints, where + ": " + std::to_string(v.count) + " vertices is more than any scan holds");
    const auto xyz = xyz_fields(v.props, where);
    std::vector<float> out;
    if (format == "ascii") {
        require(v.count <= (file.size() - pos) / (2 * v.props.size()) + 1,
                where + ": " + std::to_string(v.count) + " vertices cannot fit in the file's data");
        std::istringstream body(file.substr(pos));
        std::string line;
        // Elements before the vertices: one line each, skipped.
        for (size_t e = 0; e < vertex; ++e)
            for (uint64_t k = 0; k < elements[e].count; ++k)
                require(static_cast<bool>(std::getline(body, line)),
                        where + ": the data ends inside element " + elements[e].name);
        size_t x_word[3];
        for (int k = 0; k < 3; ++k) x_word[k] = static_cast<size_t>(xyz[k] - v.props.data());
        out.reserve(static_cast<size_t>(v.count) * 3);
        for (uint64_t n = 0; n < v.count; ++n) {
            require(static_cast<bool>(std::getline(body, line)), where + ": the data ends after " + std::to_string(n) +
                                                                     " of " + std::to_string(v.count) + " vertices");
            const std::vector<std::string> w = words_of(line);
            require(w.size() == v.props.size(), where + ": vertex " + std::to_string(n) + " has " +
                                                    std::to_string(w.size()) + " values, the header declares " +
                                                    std::to_string(v.props.size()));
            for (size_t k : x_word) {
                char* end = nullptr;
                const double val = std::strtod(w[k].c_str(), &end);
                require(end && *end == '\0',
                        where + ": vertex " + std::to_string(n) + ": '" + w[k] + "' is not a number");
                out.push_back(static_cast<float>(val));
            }
        }
        return cloud_from(std::move(out), where);
    }
    // binary_little_endian: elements before the vertices must be fixed-size to be skipped.
    uint64_t offset = 0;
    for (size_t e = 0; e < vertex; ++e) {
        for (const auto& p : elements[e].props)
            require(p.type != 'L', where + ": a list property in element " + elements[e].name + " before the vertices");
        offset += elements[e].count * elements[e].record;
        require(offset <= file.size(), where + ": element " + elements[e].name + " runs past the end of the file");
    }
    const uint64_t data_bytes = v.count * v.record;
    require(pos + offset + data_bytes <= file.size(),
            where + ": " + std::to_string(v.count) + " vertices of " + std::to_string(v.record) + " bytes need " +
                std::to_string(data_bytes) + " bytes, the file holds " +
                std::to_string(file.size() - pos - std::min<uint64_t>(offset, file.size() - pos)) + " (truncated?)");
    const auto* body = reinterpret_cast<const unsigned char*>(file.data()) + pos + offset;
    out.reserve(static_cast<size_t>(v.count) * 3);
    for (uint64_t i = 0; i < v.count; ++i)
        for (const Field* f : xyz) out.push_back(static_cast<float>(read_value(body + i * v.record + f->offset, *f)));
    return cloud_from(std::move(out), where);
}

PointCloud read_point_cloud(const std::string& path, int bin_floats_per_point) {
    const auto ends = [&](const char* ext) {
        const size_t n = std::strlen(ext);
        if (path.size() < n) return false;
        std::string tail = path.substr(path.size() - n);
        std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char c) { return std::tolower(c); });
        return tail == ext;
    };
    if (ends(".pcd")) return read_pcd(path);
    if (ends(".ply")) return read_ply(path);
    return read_lidar_bin(path, bin_floats_per_point);
}

}  // namespace offnet
