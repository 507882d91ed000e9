// save_torch_checkpoint: a StateDict as the zip file torch.save (>= 1.6) writes, so that the
// published training code's `torch.load` + `load_state_dict` takes it.
//
// Layout, as PyTorch's serializer lays it out:
//   archive/data.pkl    pickle (protocol 2) of an OrderedDict name -> tensor; each tensor is
//                       torch._utils._rebuild_tensor_v2(storage, 0, size, stride, False,
//                       OrderedDict()), the storage a persistent id
//                       ('storage', torch.FloatStorage | torch.LongStorage, key, 'cpu', numel);
//   archive/data/<key>  each storage's little-endian bytes, stored (no compression), 64-byte
//                       aligned in the file (padding in the local header's extra field, id "FB");
//   archive/version     "3\n".
// Plain zip, not zip64: a file past 4 GiB or 65535 entries is refused (safetensors has no limit).
#include <array>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include "core/text.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet {
namespace {

uint32_t crc32_of(std::string_view bytes) {
    static const std::array<uint32_t, 256> table = [] {
        std::array<uint32_t, 256> t{};
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[i] = c;
        }
        return t;
    }();
    uint32_t c = 0xFFFFFFFFu;
    for (const char b : bytes) c = table[(c ^ static_cast<uint8_t>(b)) & 0xFF] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

void put_u16(std::string& s, uint32_t v) {
    for (int i = 0; i < 2; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_u32(std::string& s, uint32_t v) {
    for (int i = 0; i < 4; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

// The pickle opcodes this writer uses (Python's pickle protocol 2).
class PickleWriter {
public:
    PickleWriter() { out_ += "\x80\x02"; }  // PROTO 2
    void mark() { out_ += '('; }
    void tuple() { out_ += 't'; }
    void empty_tuple() { out_ += ')'; }
    void reduce() { out_ += 'R'; }
    void setitems() { out_ += 'u'; }
    void persistent_id() { out_ += 'Q'; }  // BINPERSID
    void boolean(bool v) { out_ += v ? '\x88' : '\x89'; }
    void global(const std::string& module, const std::string& name) { out_ += "c" + module + "\n" + name + "\n"; }
    void text(const std::string& s) {
        out_ += 'X';  // BINUNICODE
        put_u32(out_, static_cast<uint32_t>(s.size()));
        out_ += s;
    }
    void integer(int64_t v) {
        if (v >= INT32_MIN && v <= INT32_MAX) {
            out_ += 'J';  // BININT
            put_u32(out_, static_cast<uint32_t>(static_cast<int32_t>(v)));
            return;
        }
        out_ += "\x8a\x08";  // LONG1, 8 bytes two's complement
        for (int i = 0; i < 8; ++i) out_.push_back(static_cast<char>((static_cast<uint64_t>(v) >> (8 * i)) & 0xFF));
    }
    void int_tuple(const std::vector<int64_t>& values) {
        mark();
        for (const int64_t v : values) integer(v);
        tuple();
    }
    void empty_ordered_dict() {
        global("collections", "OrderedDict");
        empty_tuple();
        reduce();
    }
    std::string finish() { return out_ + '.'; }  // STOP

private:
    std::string out_;
};

std::vector<int64_t> contiguous_strides(const std::vector<int64_t>& shape) {
    std::vector<int64_t> stride(shape.size(), 1);
    for (size_t i = shape.size(); i-- > 1;) stride[i - 1] = stride[i] * shape[i];
    return stride;
}

struct Storage {
    std::string key;
    std::string_view bytes;
};

// One tensor entry: the rebuild call with the storage's persistent id.
void pickle_tensor(PickleWriter& p, const std::vector<int64_t>& shape, const char* storage_type, const Storage& s,
                   int64_t numel) {
    p.global("torch._utils", "_rebuild_tensor_v2");
    p.mark();
    p.mark();
    p.text("storage");
    p.global("torch", storage_type);
    p.text(s.key);
    p.text("cpu");
    p.integer(numel);
    p.tuple();
    p.persistent_id();
    p.integer(0);  // storage offset
    p.int_tuple(shape);
    p.int_tuple(contiguous_strides(shape));
    p.boolean(false);        // requires_grad
    p.empty_ordered_dict();  // backward hooks
    p.tuple();
    p.reduce();
}

// Zip records: each entry's local header (with the padding that aligns its data), its data, and
// at the end the central directory.
class StoredZip {
public:
    explicit StoredZip(std::string path) : path_(std::move(path)) {}

    void add(const std::string& name, std::string_view data) {
        require(entries_.size() < 0xFFFF, path_ + ": more than 65535 entries; write a .safetensors file instead");
        const uint32_t crc = crc32_of(data);
        std::string& header = owned_.emplace_back();
        put_u32(header, 0x04034b50);
        put_u16(header, 20);  // version needed
        put_u16(header, 0);   // flags
        put_u16(header, 0);   // method: stored
        put_u16(header, 0);   // time
        put_u16(header, 0);   // date
        put_u32(header, crc);
        put_u32(header, static_cast<uint32_t>(data.size()));
        put_u32(header, static_cast<uint32_t>(data.size()));
        put_u16(header, static_cast<uint32_t>(name.size()));
        const uint64_t before_extra = offset_ + 30 + name.size();
        // An extra field is at least its 4-byte id + length; pad so that the data starts on 64.
        uint64_t pad = (64 - (before_extra + 4) % 64) % 64;
        put_u16(header, static_cast<uint32_t>(4 + pad));
        header += name;
        header += "FB";
        put_u16(header, static_cast<uint32_t>(pad));
        header.append(pad, 'Z');
        entries_.push_back({name, crc, data.size(), offset_});
        pieces_.emplace_back(header);
        pieces_.push_back(data);
        advance(header.size() + data.size());
    }

    void write() {
        std::string& central = owned_.emplace_back();
        for (const Entry& e : entries_) {
            put_u32(central, 0x02014b50);
            put_u16(central, 20);  // made by
            put_u16(central, 20);  // needed
            put_u16(central, 0);
            put_u16(central, 0);
            put_u16(central, 0);
            put_u16(central, 0);
            put_u32(central, e.crc);
            put_u32(central, static_cast<uint32_t>(e.size));
            put_u32(central, static_cast<uint32_t>(e.size));
            put_u16(central, static_cast<uint32_t>(e.name.size()));
            put_u16(central, 0);  // extra
            put_u16(central, 0);  // comment
            put_u16(central, 0);  // disk
            put_u16(central, 0);  // internal attributes
            put_u32(central, 0);  // external attributes
            put_u32(central, static_cast<uint32_t>(e.offset));
            central += e.name;
        }
        const uint64_t central_offset = offset_;
        advance(central.size());
        put_u32(central, 0x06054b50);
        put_u16(central, 0);
        put_u16(central, 0);
        put_u16(central, static_cast<uint32_t>(entries_.size()));
        put_u16(central, static_cast<uint32_t>(entries_.size()));
        put_u32(central, static_cast<uint32_t>(offset_ - central_offset));
        put_u32(central, static_cast<uint32_t>(central_offset));
        put_u16(central, 0);  // comment
        pieces_.emplace_back(central);
        write_file_atomic(path_, pieces_, "checkpoint");
    }

private:
    struct Entry {
        std::string name;
        uint32_t crc;
        uint64_t size;
        uint64_t offset;
    };
    void advance(uint64_t bytes) {
        offset_ += bytes;
        require(offset_ < 0xFFFFFFFFull, path_ + ": the checkpoint would pass 4 GiB, more than a plain zip holds; "
                                                 "write a .safetensors file instead");
    }
    std::string path_;
    std::deque<std::string> owned_;  // headers; a deque keeps the views into them valid
    std::vector<std::string_view> pieces_;
    std::vector<Entry> entries_;
    uint64_t offset_ = 0;
};

}  // namespace

void save_torch_checkpoint(const std::string& path, const StateDict& state) {
    PickleWriter p;
    p.empty_ordered_dict();
    p.mark();
    std::vector<Storage> storages;
    // Float entries then int64 ones, each in name order (load_state_dict matches by name).
    for (const auto& [name, t] : state.tensors) {
        require(shape_numel(t.shape) == t.numel(), path + ": entry '" + name + "' has shape " + t.shape_str() +
                                                       " but " + std::to_string(t.numel()) + " values");
        storages.push_back({std::to_string(storages.size()), {reinterpret_cast<const char*>(t.ptr()), t.bytes()}});
        p.text(name);
        pickle_tensor(p, t.shape, "FloatStorage", storages.back(), t.numel());
    }
    for (const auto& [name, v] : state.int64s) {
        require(!state.tensors.count(name), path + ": entry '" + name + "' is both float32 and int64");
        const std::vector<int64_t> shape = state.int64_shape(name);
        require(shape_numel(shape) == static_cast<int64_t>(v.size()), path + ": int64 entry '" + name + "' has shape " +
                                                                          shape_to_string(shape) + " but " +
                                                                          std::to_string(v.size()) + " values");
        storages.push_back(
            {std::to_string(storages.size()), {reinterpret_cast<const char*>(v.data()), v.size() * sizeof(int64_t)}});
        p.text(name);
        pickle_tensor(p, shape, "LongStorage", storages.back(), static_cast<int64_t>(v.size()));
    }
    p.setitems();
    const std::string pickle = p.finish();

    StoredZip zip(path);
    zip.add("archive/data.pkl", pickle);
    for (const Storage& s : storages) zip.add("archive/data/" + s.key, s.bytes);
    zip.add("archive/version", "3\n");
    zip.write();
}

void require_checkpoint_output_name(const std::string& path) {
    if (!ends_with(path, ".safetensors") && !ends_with(path, ".pth") && !ends_with(path, ".pt") &&
        !ends_with(path, ".ckpt"))
        throw InvalidArgument(path +
                              ": a checkpoint is written as .safetensors, or as .pth/.pt/.ckpt (torch.save's zip)");
}

void save_checkpoint(const std::string& path, const StateDict& state) {
    require_checkpoint_output_name(path);
    if (ends_with(path, ".safetensors")) return save_safetensors(path, state);
    save_torch_checkpoint(path, state);
}

}  // namespace offnet
