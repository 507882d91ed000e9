// Legacy torch.save files (torch < 1.6, or `_use_new_zipfile_serialization=False`; e.g. the public
// SNE-RoadSeg weights, saved by torch 1.1). torch/serialization.py `_legacy_save` writes, back to
// back in one file:
//   1. pickle: the magic number 0x1950a86a20f9469cfc6c     2. pickle: the protocol version 1001
//   3. pickle: sys_info {protocol_version, little_endian, type_sizes}
//   4. pickle: the object, tensors and storages as in the zip format but with the persistent id
//      ('storage', torch.FloatStorage, root_key, location, numel, view_metadata)
//   5. pickle: the list of storage keys, in the order their bytes follow
//   6. per key: the element count as a little-endian int64, then count * element_size raw bytes.
// The pickles go through the same allow-listed interpreter and hooks as zip checkpoints. The file is
// read whole, and every size in it is checked against the bytes left before anything is allocated.
#include <cstring>
#include <fstream>
#include <limits>

#include "reference/io/torch_pickle.hpp"

namespace offnet::torch_io {

using pickle::Arena;
using pickle::Kind;
using pickle::Value;

namespace {

// LONG1 payload of the magic number: little-endian two's complement.
constexpr unsigned char kMagic[10] = {0x6c, 0xfc, 0x9c, 0x46, 0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19};
constexpr int64_t kProtocolVersion = 1001;

std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    require(f.good(), path + ": cannot open checkpoint (missing file or no permission)");
    const std::streamoff size = f.tellg();
    require(size >= 0, path + ": cannot read checkpoint size");
    std::string bytes(static_cast<size_t>(size), '\0');
    f.seekg(0);
    f.read(bytes.data(), size);
    require(f.gcount() == size, path + ": read error");
    return bytes;
}

uint64_t le64(const char* p) {
    uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(p[i]);
    return v;
}

// Storages are slices of the file buffer: nothing is copied before the entries themselves.
class FileStorages : public StorageSource {
public:
    FileStorages(const TorchHooks& hooks, std::vector<std::string_view> bytes)
        : hooks_(hooks), bytes_(std::move(bytes)) {}
    std::string_view load(size_t index, const std::string&) override { return bytes_[index]; }
    std::string name(size_t index) const override { return hooks_.storages[index].key; }

private:
    const TorchHooks& hooks_;
    std::vector<std::string_view> bytes_;
};

class LegacyReader {
public:
    LegacyReader(const std::string& path, const EntryCheck& check)
        : check_(check), path_(path), where_(path + " (legacy torch.save file)"), in_(read_file(path)),
          hooks_(where_, PidForm::Legacy) {}

    StateDict read() {
        pos_ = legacy_magic_length(in_.substr(0, kCheckpointSniffBytes));
        require(pos_ > 0, where_ + ": does not start with the legacy magic number");
        require(pos_ < in_.size() && in_[pos_] == '.', where_ + ": the magic-number pickle has no STOP (truncated?)");
        ++pos_;

        const Value* version = next_pickle("protocol-version pickle");
        require(version->is(Kind::Int) && version->integer == kProtocolVersion,
                where_ + ": protocol version is " + describe(version) + ", expected 1001");
        const Value* sys_info = next_pickle("sys_info pickle");
        require(sys_info->is(Kind::Dict),
                where_ + ": sys_info is a " + std::string(pickle::kind_name(sys_info->kind)) + ", expected a dict");
        const Value* little = sys_info->find("little_endian");
        require(little && little->is(Kind::Bool), where_ + ": sys_info has no little_endian flag");
        // Old torch wrote storages in the machine's byte order; newer torch converts them. The
        // flag cannot tell which, so big-endian files are refused rather than guessed at.
        require(little->boolean, where_ + ": written on a big-endian machine, which is not supported: load and "
                                          "re-save it on a little-endian one");

        const Value* root = next_pickle("object pickle");
        const Value* keys = next_pickle("storage key list");
        require(keys->is(Kind::List), where_ + ": the storage key list is a " +
                                          std::string(pickle::kind_name(keys->kind)) + ", expected a list");
        std::vector<std::string_view> bytes = locate_storages(keys->items);
        require(pos_ == in_.size(), where_ + ": " + std::to_string(in_.size() - pos_) +
                                        " bytes of trailing data after the last storage, expected the end of the file");

        const Value* dict = find_state_dict(root, where_);
        FileStorages storages(hooks_, std::move(bytes));
        return collect_state_dict(dict, hooks_, storages, path_, where_, check_);
    }

private:
    const Value* next_pickle(const std::string& what) {
        require(pos_ < in_.size(), where_ + ": file ends before the " + what + " (truncated?)");
        return pickle::read_pickle(in_, pos_, hooks_, arena_, where_ + ": " + what);
    }

    static std::string describe(const Value* v) {
        return v->is(Kind::Int) ? std::to_string(v->integer) : std::string("a ") + pickle::kind_name(v->kind);
    }

    // Walks the storage data after the key list: each key must be a storage the object pickle used,
    // each such storage must be listed once, and its bytes must be in the file.
    std::vector<std::string_view> locate_storages(const std::vector<Value*>& keys) {
        std::vector<std::string_view> bytes(hooks_.storages.size());
        std::vector<bool> listed(hooks_.storages.size(), false);
        for (const Value* k : keys) {
            require(k->is(Kind::String), where_ + ": the storage key list holds a " +
                                             std::string(pickle::kind_name(k->kind)) + ", expected str");
            const std::string storage = "storage '" + k->text + "'";
            const int64_t found = hooks_.find_storage(k->text);
            require(found >= 0,
                    where_ + ": the storage key list names " + storage + ", which no tensor in the object pickle uses");
            const size_t index = static_cast<size_t>(found);
            require(!listed[index], where_ + ": the storage key list names " + storage + " twice");
            listed[index] = true;

            const StorageRef& s = hooks_.storages[index];
            require(in_.size() - pos_ >= 8,
                    where_ + ": file ends inside the element count of " + storage + " (truncated?)");
            const uint64_t count = le64(&in_[pos_]);
            pos_ += 8;
            require(count == static_cast<uint64_t>(s.numel), where_ + ": " + storage + " holds " +
                                                                 std::to_string(count) +
                                                                 " elements in the file, but the "
                                                                 "object pickle declares " +
                                                                 std::to_string(s.numel));
            uint64_t size = 0;
            const uint64_t left = in_.size() - pos_;
            require(!__builtin_mul_overflow(count, static_cast<uint64_t>(s.type->element_size), &size) && size <= left,
                    where_ + ": " + storage + " needs " + std::to_string(count) + " x " +
                        std::to_string(s.type->element_size) + " bytes, the file has " + std::to_string(left) +
                        " left (truncated?)");
            bytes[index] = std::string_view(in_).substr(pos_, static_cast<size_t>(size));
            pos_ += static_cast<size_t>(size);
        }
        for (size_t i = 0; i < listed.size(); ++i)
            require(listed[i], where_ + ": storage '" + hooks_.storages[i].key +
                                   "' is used by the object pickle but missing from the storage key list");
        return bytes;
    }

    const EntryCheck& check_;
    const std::string path_;
    const std::string where_;
    const std::string in_;
    size_t pos_ = 0;
    Arena arena_;
    TorchHooks hooks_;
};

}  // namespace

size_t legacy_magic_length(const std::string& head) {
    // PROTO n, FRAME (protocol 4+, 8-byte length), LONG1 of 10 bytes; torch writes protocol 2.
    auto at = [&](size_t i) { return i < head.size() ? static_cast<unsigned char>(head[i]) : -1; };
    if (at(0) != 0x80 || at(1) < 2 || at(1) > 5) return 0;
    size_t i = 2;
    if (at(1) >= 4 && at(i) == 0x95) i += 9;
    if (at(i) != 0x8a || at(i + 1) != static_cast<int>(sizeof kMagic) || head.size() < i + 2 + sizeof kMagic) return 0;
    if (std::memcmp(&head[i + 2], kMagic, sizeof kMagic) != 0) return 0;
    return i + 2 + sizeof kMagic;
}

StateDict read_torch_legacy(const std::string& path, const EntryCheck& check) {
    return LegacyReader(path, check).read();
}

}  // namespace offnet::torch_io
