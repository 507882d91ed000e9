// safetensors (https://github.com/huggingface/safetensors, format description in its README):
// 8-byte little-endian header length N, N bytes of JSON {name: {"dtype", "shape", "data_offsets":
// [begin, end]}, "__metadata__": {str: str}}, then the data; offsets are relative to the data start.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <new>
#include <sstream>

#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "reference/io/json_reader.hpp"

namespace offnet {

// Entry bytes are copied straight into host floats/int64s.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian host assumed");

namespace {

// The reference implementation's limit. Memory stays bounded below it: the metadata's strings are
// checked, not kept, and the parsed tree holds at most 2^20 values (json_reader.cpp).
constexpr uint64_t kMaxHeaderBytes = uint64_t(100) << 20;

int dtype_size(const std::string& dtype) {
    static const std::pair<const char*, int> sizes[] = {{"F64", 8},  {"F32", 4},     {"F16", 2},    {"BF16", 2},
                                                        {"I64", 8},  {"I32", 4},     {"I16", 2},    {"I8", 1},
                                                        {"U64", 8},  {"U32", 4},     {"U16", 2},    {"U8", 1},
                                                        {"BOOL", 1}, {"F8_E4M3", 1}, {"F8_E5M2", 1}};
    for (const auto& [name, size] : sizes)
        if (dtype == name) return size;
    return 0;
}

std::string read_whole_file(const std::string& path) {
    require_input_file(path, "safetensors file");
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    require(f.good(), path + ": cannot open safetensors file (missing file or no permission)");
    std::streamoff size = f.tellg();
    require(size >= 0, path + ": cannot determine the file size");
    std::string bytes(static_cast<size_t>(size), '\0');
    f.seekg(0);
    f.read(bytes.data(), size);
    require(f.gcount() == size, path + ": read error");
    return bytes;
}

std::vector<int64_t> shape_of(const json::Value& v, const std::string& what) {
    require(v.type == json::Type::Array, what + ": 'shape' is not an array");
    std::vector<int64_t> shape;
    int64_t numel = 1;
    for (const json::Value& d : v.items) {
        require(d.type == json::Type::Number && d.is_integer && d.integer >= 0,
                what + ": 'shape' has an element that is not a non-negative integer");
        require(!__builtin_mul_overflow(numel, d.integer, &numel) && numel <= (int64_t(1) << 40),
                what + ": shape is implausibly large");
        shape.push_back(d.integer);
    }
    return shape;
}

std::string json_escape(const std::string& s) {
    std::string out;
    for (char c : s) {
        unsigned char u = static_cast<unsigned char>(c);
        if (c == '"' || c == '\\') {
            out += '\\';
            out += c;
        } else if (u < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", u);
            out += buf;
        } else {
            out += c;
        }
    }
    return out;
}

StateDict parse_safetensors(const std::string& path, const std::string& file, const EntryCheck& check) {
    require(file.size() >= 8, path + ": too short for a safetensors file (" + std::to_string(file.size()) +
                                  " bytes; need the 8-byte header length)");
    uint64_t header_len = 0;
    for (int i = 7; i >= 0; --i)
        header_len = (header_len << 8) | static_cast<unsigned char>(file[static_cast<size_t>(i)]);
    require(header_len <= file.size() - 8, path + ": safetensors header length " + std::to_string(header_len) +
                                               " exceeds the file (" + std::to_string(file.size()) +
                                               " bytes): truncated, or not a safetensors file");
    require(header_len <= kMaxHeaderBytes, path + ": safetensors header of " + std::to_string(header_len) +
                                               " bytes, more than the format's limit of " +
                                               std::to_string(kMaxHeaderBytes));
    const std::string where = path + ": safetensors header";
    json::Value header = json::parse(file.substr(8, static_cast<size_t>(header_len)), where, "__metadata__");
    require(header.type == json::Type::Object,
            where + " is a JSON " + json::type_name(header.type) + ", expected an object");
    const char* data = file.data() + 8 + header_len;
    const uint64_t data_size = file.size() - 8 - header_len;

    // First every entry's description, then the layout check, then the data: nothing is
    // allocated for an entry before the whole header has been found consistent.
    struct Entry {
        const std::string* name;
        bool is_f32;
        std::vector<int64_t> shape;
        int64_t begin, end;
    };
    std::vector<Entry> entries;
    std::map<std::string, bool> seen;
    for (const auto& [name, entry] : header.members) {
        if (name == "__metadata__") {
            // The format: a flat {string: string} map (the reference implementation refuses others).
            // json::parse checked its entries and kept none; what is left to check is its kind.
            require(entry.type == json::Type::Object,
                    path + ": __metadata__ is a JSON " + json::type_name(entry.type) + ", expected an object");
            continue;
        }
        const std::string what = path + ": entry '" + name + "'";
        require(entry.type == json::Type::Object, what + " is not a JSON object");
        require(seen.emplace(name, true).second, what + " appears twice");
        const json::Value* dtype = entry.find("dtype");
        const json::Value* shape_v = entry.find("shape");
        const json::Value* offsets = entry.find("data_offsets");
        require(dtype && dtype->type == json::Type::String, what + " has no string 'dtype'");
        require(shape_v, what + " has no 'shape'");
        require(offsets && offsets->type == json::Type::Array && offsets->items.size() == 2 &&
                    offsets->items[0].is_integer && offsets->items[1].is_integer,
                what + " has no 'data_offsets' [begin, end]");
        const int elem = dtype_size(dtype->text);
        require(elem > 0, what + " has unknown dtype '" + dtype->text + "'");
        require(dtype->text == "F32" || dtype->text == "I64",
                what + " has dtype " + dtype->text + "; only F32 and I64 are supported");
        std::vector<int64_t> shape = shape_of(*shape_v, what);
        const int64_t numel = shape_numel(shape);
        const int64_t begin = offsets->items[0].integer, end = offsets->items[1].integer;
        require(begin >= 0 && begin <= end && static_cast<uint64_t>(end) <= data_size,
                what + ": data_offsets [" + std::to_string(begin) + ", " + std::to_string(end) + "] lie outside the " +
                    std::to_string(data_size) + " data bytes (truncated file?)");
        require(end - begin == numel * elem, what + ": data_offsets cover " + std::to_string(end - begin) +
                                                 " bytes, but " + dtype->text + " of shape " + shape_to_string(shape) +
                                                 " needs " + std::to_string(numel * elem));
        entries.push_back({&name, dtype->text == "F32", std::move(shape), begin, end});
    }
    // The format requires the entries' byte ranges to tile the data exactly: in order of offset,
    // each begins where the one before ends, with no hole and no overlap, and the last ends the file.
    std::vector<const Entry*> by_offset;
    by_offset.reserve(entries.size());
    for (const Entry& e : entries) by_offset.push_back(&e);
    std::sort(by_offset.begin(), by_offset.end(), [](const Entry* x, const Entry* y) {
        return x->begin != y->begin ? x->begin < y->begin : x->end < y->end;
    });
    int64_t covered = 0;
    for (const Entry* e : by_offset) {
        require(e->begin == covered,
                path + ": entry '" + *e->name + "' starts at data byte " + std::to_string(e->begin) + ", expected " +
                    std::to_string(covered) +
                    (e->begin < covered ? " (it overlaps the entry before it)" : " (a hole before it)") +
                    ": entries must tile the data without gaps or overlaps");
        covered = e->end;
    }
    require(static_cast<uint64_t>(covered) == data_size, path + ": the entries cover " + std::to_string(covered) +
                                                             " of the " + std::to_string(data_size) +
                                                             " data bytes (trailing bytes?)");

    if (check) {
        StateDict shapes;
        for (const Entry& e : entries) {
            if (e.is_f32) {
                Tensor shape_only;
                shape_only.shape = e.shape;
                shapes.tensors.emplace(*e.name, std::move(shape_only));
            } else {
                shapes.int64s.emplace(*e.name, std::vector<int64_t>{});
                shapes.int64_shapes.emplace(*e.name, e.shape);
            }
        }
        run_entry_check(check, shapes, path);
    }

    StateDict out;
    for (const Entry& e : entries) {
        const size_t bytes = static_cast<size_t>(e.end - e.begin);
        if (e.is_f32) {
            Tensor t(e.shape);
            if (bytes) std::memcpy(t.ptr(), data + e.begin, bytes);
            out.tensors.emplace(*e.name, std::move(t));
        } else {
            std::vector<int64_t> values(bytes / 8);
            if (bytes) std::memcpy(values.data(), data + e.begin, bytes);
            out.int64s.emplace(*e.name, std::move(values));
            out.int64_shapes.emplace(*e.name, e.shape);
        }
    }
    return out;
}

}  // namespace

StateDict load_safetensors(const std::string& path, const EntryCheck& check) {
    try {
        StateDict state = parse_safetensors(path, read_whole_file(path), check);
        require_finite_entries(state, path);
        return state;
    } catch (const std::bad_alloc&) {
        throw Error(path + ": out of memory while reading the safetensors file");
    }
}

void save_safetensors(const std::string& path, const StateDict& state) {
    // Entries in name order (both maps are sorted; merge them), data packed in the same order.
    struct Item {
        const std::string* name;
        const char* dtype;
        std::vector<int64_t> shape;
        const char* bytes;
        size_t size;
    };
    std::map<std::string, Item> items;
    for (const auto& [name, t] : state.tensors) {
        require(shape_numel(t.shape) == t.numel(), path + ": entry '" + name + "' has shape " + t.shape_str() +
                                                       " but " + std::to_string(t.numel()) + " values");
        items[name] = {&name, "F32", t.shape, reinterpret_cast<const char*>(t.ptr()), t.bytes()};
    }
    for (const auto& [name, v] : state.int64s) {
        require(!state.tensors.count(name), path + ": entry '" + name + "' is both float32 and int64");
        std::vector<int64_t> shape = state.int64_shape(name);
        require(shape_numel(shape) == static_cast<int64_t>(v.size()), path + ": int64 entry '" + name + "' has shape " +
                                                                          shape_to_string(shape) + " but " +
                                                                          std::to_string(v.size()) + " values");
        items[name] = {&name, "I64", shape, reinterpret_cast<const char*>(v.data()), v.size() * sizeof(int64_t)};
    }

    std::ostringstream h;
    h << "{\"__metadata__\":{\"format\":\"pt\"}";
    size_t offset = 0;
    for (const auto& [name, it] : items) {
        h << ",\"" << json_escape(name) << "\":{\"dtype\":\"" << it.dtype << "\",\"shape\":[";
        for (size_t i = 0; i < it.shape.size(); ++i) h << (i ? "," : "") << it.shape[i];
        h << "],\"data_offsets\":[" << offset << "," << offset + it.size << "]}";
        offset += it.size;
    }
    h << "}";
    std::string header = h.str();
    header.append((8 - header.size() % 8) % 8, ' ');  // keeps the data 8-byte aligned

    char len[8];
    const uint64_t n = header.size();
    for (int i = 0; i < 8; ++i) len[i] = static_cast<char>((n >> (8 * i)) & 0xff);
    std::vector<std::string_view> pieces = {std::string_view(len, 8), header};
    for (const auto& [name, it] : items) pieces.emplace_back(it.bytes, it.size);
    write_file_atomic(path, pieces, "safetensors file");
}

}  // namespace offnet
