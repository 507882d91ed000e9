// What the two torch.save readers share (private to reference/io): the allow-listed pickle hooks that
// turn tensors and storages into references, and the step from those references to a StateDict.
// checkpoint_torch.cpp reads zip checkpoints, checkpoint_legacy.cpp the older non-zip format; they
// differ only in how storages are named in the pickle and where their bytes lie.
#pragma once
#include <cstdint>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"
#include "reference/io/pickle_reader.hpp"

namespace offnet::torch_io {

struct StorageType {
    const char* storage_name;  // torch.<name>
    const char* dtype;         // torch dtype name, for messages
    int element_size;
};

struct StorageRef {
    const StorageType* type;
    std::string key;  // zip: entry `<folder>/data/<key>`; legacy: the root key of the key list
    int64_t numel;    // as declared in the persistent id
};

struct TensorRef {
    size_t storage;  // index into TorchHooks::storages
    int64_t offset;
    std::vector<int64_t> sizes, strides;
};

// How the persistent id of a storage looks. Zip: ('storage', type, key, location, numel). Legacy:
// ('storage', type, root_key, location, numel, view_metadata).
enum class PidForm { Zip, Legacy };

class TorchHooks : public pickle::PickleHooks {
public:
    TorchHooks(std::string where, PidForm form) : where_(std::move(where)), form_(form) {}

    std::vector<StorageRef> storages;
    std::vector<TensorRef> tensors;

    pickle::Value* global(pickle::Arena& arena, const std::string& module, const std::string& name) override;
    pickle::Value* reduce(pickle::Arena& arena, pickle::Value* callable, pickle::Value* args) override;
    pickle::Value* persistent_load(pickle::Arena& arena, pickle::Value* pid) override;
    void build(pickle::Value* object, pickle::Value* state) override;

    static bool is_tensor(const pickle::Value* v) { return v->is(pickle::Kind::Object) && v->name == "tensor"; }
    // Index in `storages` of the storage with this key, or -1 when the pickle never used it.
    int64_t find_storage(const std::string& key) const;

private:
    std::vector<int64_t> int_tuple(const pickle::Value* v, const char* what) const;
    pickle::Value* rebuild_tensor(pickle::Arena& arena, const std::vector<pickle::Value*>& a);

    std::string where_;
    PidForm form_;
    std::unordered_map<std::string, size_t> storage_index_;  // storage key -> index in storages
};

// Where the bytes of each storage come from. load() is called once per storage, on its first use;
// release() after its last use, so that a reader that copied the bytes can drop them.
class StorageSource {
public:
    virtual ~StorageSource() = default;
    // Bytes of storage `index`, little-endian. `what` names the entry that needs it, for messages.
    virtual std::string_view load(size_t index, const std::string& what) = 0;
    virtual void release(size_t) {}
    // The storage as messages name it.
    virtual std::string name(size_t index) const = 0;
};

// The state_dict inside the pickled root: the root itself, or one level or two of
// {"state_dict" | "model" | "net" | "model_state_dict": ...}.
const pickle::Value* find_state_dict(const pickle::Value* root, const std::string& where);

// Copies every entry of `dict` out of its storage: float32 and int64 only, `module.` stripped,
// each view checked against the storage it reads. `where` prefixes structural messages, `path`
// the per-entry ones.
// `check` (may be empty) sees the entries' shapes before any storage is read.
StateDict collect_state_dict(const pickle::Value* dict, const TorchHooks& hooks, StorageSource& source,
                             const std::string& path, const std::string& where, const EntryCheck& check);

// Runs `read` and turns allocation failures (corrupt sizes) into an Error naming the file.
template <class F>
StateDict guard_allocations(const std::string& path, F&& read) {
    try {
        return read();
    } catch (const std::bad_alloc&) {
        throw Error(path + ": out of memory while reading the checkpoint (corrupt sizes?)");
    } catch (const std::length_error&) {
        throw Error(path + ": implausible sizes in the checkpoint");
    }
}

// Legacy (non-zip) torch.save files, in checkpoint_legacy.cpp.
// Length of the magic-number pickle that starts such a file (without its STOP), 0 if `head` does
// not start with one. Looks at no more than kCheckpointSniffBytes bytes.
size_t legacy_magic_length(const std::string& head);
StateDict read_torch_legacy(const std::string& path, const EntryCheck& check);

}  // namespace offnet::torch_io
