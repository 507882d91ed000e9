// PyTorch checkpoints, and the zip format in particular. torch.save (>= 1.6) writes a zip holding
// `<folder>/data.pkl`, a pickle of the object graph in which every tensor is a call
// `_rebuild_tensor_v2(storage, offset, size, stride, ...)` and every storage is a persistent id
// ('storage', torch.FloatStorage, key, device, numel) whose bytes are the zip entry
// `<folder>/data/<key>`. Older torch (and `_use_new_zipfile_serialization=False`) writes the same
// pickle, with a slightly different persistent id, into a plain file followed by the raw storages:
// that format is read by checkpoint_legacy.cpp with the hooks and entry collection defined here.
// We interpret the pickle with an allow-list: only the handful of globals torch uses for tensors
// are accepted, nothing is called.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "offnet/file_io.hpp"
#include "reference/io/torch_pickle.hpp"
#include "reference/io/zip_archive.hpp"

namespace offnet {

// Entry bytes are copied straight into host floats/int64s.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian host assumed");

namespace torch_io {

using pickle::Arena;
using pickle::Kind;
using pickle::Value;

namespace {

// Every legacy typed-storage class torch pickles; only float32 and int64 can become entries, the
// others are accepted by the reader so that the error can name the entry and its dtype.
constexpr StorageType kStorageTypes[] = {
    {"FloatStorage", "float32", 4},
    {"LongStorage", "int64", 8},
    {"DoubleStorage", "float64", 8},
    {"HalfStorage", "float16", 2},
    {"BFloat16Storage", "bfloat16", 2},
    {"IntStorage", "int32", 4},
    {"ShortStorage", "int16", 2},
    {"CharStorage", "int8", 1},
    {"ByteStorage", "uint8", 1},
    {"BoolStorage", "bool", 1},
    {"ComplexFloatStorage", "complex64", 8},
    {"ComplexDoubleStorage", "complex128", 16},
};

const StorageType* storage_type(const std::string& name) {
    for (const auto& t : kStorageTypes)
        if (name == t.storage_name) return &t;
    return nullptr;
}

constexpr const char* kDtypeNames[] = {"float32", "float", "float64", "double", "float16", "half", "bfloat16", "int64",
                                       "long",    "int32", "int",     "int16",  "short",   "int8", "uint8",    "bool"};

bool is_dtype_name(const std::string& name) {
    for (const char* d : kDtypeNames)
        if (name == d) return true;
    return false;
}

// A name from the file, fit for a message: a damaged file can put any bytes (NUL included) and
// any length there, so it is escaped and cut at 80 bytes.
std::string shown_name(const std::string& s) {
    constexpr size_t kShown = 80;
    return offnet::printable(s.substr(0, kShown)) + (s.size() > kShown ? "..." : "");
}

}  // namespace

Value* TorchHooks::global(Arena& arena, const std::string& module, const std::string& name) {
    bool allowed = (module == "collections" && name == "OrderedDict") ||
                   (module == "torch._utils" && (name == "_rebuild_tensor_v2" || name == "_rebuild_parameter" ||
                                                 name == "_rebuild_parameter_with_state")) ||
                   (module == "torch" && (storage_type(name) || is_dtype_name(name)));
    if (!allowed) {
        const std::string hint = " (only tensors, OrderedDicts and plain values can be loaded, not a whole pickled "
                                 "nn.Module or other Python object: save model.state_dict() instead)";
        throw Error("forbidden global '" + shown_name(module) + " " + shown_name(name) + "' in " + where_ +
                    ": it was not executed" + hint);
    }
    Value* g = arena.make(Kind::Global);
    g->text = module;
    g->name = name;
    return g;
}

Value* TorchHooks::reduce(Arena& arena, Value* callable, Value* args) {
    const std::string& fn = callable->name;
    const auto& a = args->items;
    if (fn == "OrderedDict") {
        require(a.empty(), where_ + ": OrderedDict called with arguments (unsupported form)");
        return arena.make(Kind::Dict);
    }
    if (fn == "_rebuild_tensor_v2") return rebuild_tensor(arena, a);
    if (fn == "_rebuild_parameter" || fn == "_rebuild_parameter_with_state") {
        require(!a.empty() && is_tensor(a[0]), where_ + ": " + fn + " without a tensor argument");
        return a[0];
    }
    throw Error(where_ + ": calling '" + callable->text + " " + fn + "' is not supported");
}

Value* TorchHooks::persistent_load(Arena& arena, Value* pid) {
    const auto& p = pid->items;
    const bool legacy = form_ == PidForm::Legacy;
    require(pid->is(Kind::Tuple) && p.size() == (legacy ? 6u : 5u) && p[0]->is(Kind::String) && p[0]->text == "storage",
            where_ + (legacy ? ": unsupported persistent id (expected ('storage', type, key, device, numel, view))"
                             : ": unsupported persistent id (expected ('storage', type, key, device, numel))"));
    require(p[1]->is(Kind::Global) && storage_type(p[1]->name), where_ + ": persistent id has no storage type");
    require(p[2]->is(Kind::String), where_ + ": storage key is not a string");
    require(p[4]->is(Kind::Int) && p[4]->integer >= 0,
            where_ + ": storage '" + p[2]->text + "' has a bad element count");
    // A view of a bigger storage; torch >= 0.4 always writes None here, and its tensors address
    // the root storage directly.
    require(!legacy || p[5]->is(Kind::None),
            where_ + ": storage '" + p[2]->text +
                "' is a storage view (view_metadata, written by torch < 0.4); "
                "such files are not supported: load and re-save it with a newer torch");
    const StorageType* type = storage_type(p[1]->name);
    // Views of one tensor share a storage: resolve the key once.
    auto [it, added] = storage_index_.emplace(p[2]->text, storages.size());
    const size_t index = it->second;
    if (added) {
        storages.push_back({type, p[2]->text, p[4]->integer});
    } else {
        require(storages[index].type == type,
                where_ + ": storage '" + p[2]->text + "' is used with two different dtypes");
        require(storages[index].numel == p[4]->integer,
                where_ + ": storage '" + p[2]->text + "' is declared with two different element counts");
    }
    Value* v = arena.make(Kind::Object);
    v->name = "storage";
    v->object_index = index;
    return v;
}

void TorchHooks::build(Value* object, Value*) {
    // A state_dict is an OrderedDict carrying a `_metadata` attribute (module versions), and a
    // Parameter may carry extra attributes; neither matters for the values.
    require(object->is(Kind::Dict) || is_tensor(object), where_ + ": pickle sets attributes (BUILD) on a " +
                                                             pickle::kind_name(object->kind) +
                                                             ", expected a dict or tensor");
}

int64_t TorchHooks::find_storage(const std::string& key) const {
    auto it = storage_index_.find(key);
    return it == storage_index_.end() ? -1 : static_cast<int64_t>(it->second);
}

std::vector<int64_t> TorchHooks::int_tuple(const Value* v, const char* what) const {
    require(v->is(Kind::Tuple), where_ + ": tensor " + what + " is not a tuple");
    std::vector<int64_t> out;
    for (const Value* x : v->items) {
        require(x->is(Kind::Int) && x->integer >= 0,
                where_ + ": tensor " + what + " has a non-integer or negative element");
        out.push_back(x->integer);
    }
    return out;
}

Value* TorchHooks::rebuild_tensor(Arena& arena, const std::vector<Value*>& a) {
    // (storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
    require(a.size() == 6 || a.size() == 7,
            where_ + ": _rebuild_tensor_v2 with " + std::to_string(a.size()) + " arguments, expected 6 or 7");
    require(a[0]->is(Kind::Object) && a[0]->name == "storage", where_ + ": _rebuild_tensor_v2 without a storage");
    require(a[1]->is(Kind::Int) && a[1]->integer >= 0, where_ + ": tensor has a bad storage offset");
    TensorRef t{a[0]->object_index, a[1]->integer, int_tuple(a[2], "size"), int_tuple(a[3], "stride")};
    require(t.sizes.size() == t.strides.size(), where_ + ": tensor size and stride differ in rank");
    tensors.push_back(std::move(t));
    Value* v = arena.make(Kind::Object);
    v->name = "tensor";
    v->object_index = tensors.size() - 1;
    return v;
}

const Value* find_state_dict(const Value* root, const std::string& where) {
    require(root->is(Kind::Dict), where + ": checkpoint holds a " + std::string(pickle::kind_name(root->kind)) +
                                      ", expected a dict of tensors (a state_dict)");
    const Value* d = root;
    for (int depth = 0; depth < 2; ++depth) {
        bool all_tensors = !d->entries.empty();
        for (const auto& kv : d->entries) all_tensors = all_tensors && TorchHooks::is_tensor(kv.second);
        if (all_tensors) return d;
        const Value* inner = nullptr;
        for (const char* key : {"state_dict", "model_state_dict", "model", "net"}) {
            const Value* v = d->find(key);
            if (v && v->is(Kind::Dict)) {
                inner = v;
                break;
            }
        }
        if (!inner) break;
        d = inner;
    }
    return d;
}

namespace {

// Entries that alias one storage (tied weights) may copy its bytes more than once; beyond this
// much, a file that names one storage many times is refused rather than expanded.
constexpr int64_t kAliasSlackBytes = int64_t(64) << 20;

// True when no two indices of the view address the same element (a stride-0 or expand()ed view
// does): with the dimensions of size > 1 sorted by stride, each stride must step past the whole
// extent of the smaller ones. This admits every view torch.save writes for a state_dict
// (contiguous, transposed, sliced) and bounds a view's size by its storage's.
bool view_is_non_overlapping(const TensorRef& t) {
    std::vector<std::pair<int64_t, int64_t>> dims;  // (stride, size)
    for (size_t d = 0; d < t.sizes.size(); ++d)
        if (t.sizes[d] > 1) dims.emplace_back(t.strides[d], t.sizes[d]);
    std::sort(dims.begin(), dims.end());
    int64_t extent = 0;  // largest offset reachable with the dimensions so far
    for (const auto& [stride, size] : dims) {
        if (stride <= extent) return false;
        int64_t span = 0;
        if (__builtin_mul_overflow(stride, size - 1, &span) || __builtin_add_overflow(extent, span, &extent))
            return false;
    }
    return true;
}

int64_t checked_numel(const std::vector<int64_t>& sizes, const std::string& what) {
    int64_t n = 1;
    for (int64_t s : sizes) {
        require(!__builtin_mul_overflow(n, s, &n) && n <= (int64_t(1) << 32),
                what + ": tensor of shape " + shape_to_string(sizes) + " is implausibly large");
    }
    return n;
}

// Copies the (possibly strided) view out of its storage bytes into `dst`, in C order.
void gather_view(const TensorRef& t, std::string_view storage, int elem, int64_t numel, char* dst) {
    if (numel == 0) return;
    const size_t rank = t.sizes.size();
    bool contiguous = true;  // the common case: one memcpy
    for (int64_t d = static_cast<int64_t>(rank) - 1, expect = 1; d >= 0; --d) {
        if (t.sizes[static_cast<size_t>(d)] != 1 && t.strides[static_cast<size_t>(d)] != expect) contiguous = false;
        expect *= t.sizes[static_cast<size_t>(d)];
    }
    if (contiguous) {
        std::memcpy(dst, &storage[static_cast<size_t>(t.offset * elem)], static_cast<size_t>(numel * elem));
        return;
    }
    std::vector<int64_t> index(rank, 0);
    int64_t src = t.offset;  // element offset of the current index
    for (int64_t i = 0; i < numel; ++i) {
        std::memcpy(dst + i * elem, &storage[static_cast<size_t>(src * elem)], static_cast<size_t>(elem));
        // Advance the multi-index, last dimension fastest.
        for (size_t d = rank; d-- > 0;) {
            if (++index[d] < t.sizes[d]) {
                src += t.strides[d];
                break;
            }
            src -= t.strides[d] * (t.sizes[d] - 1);
            index[d] = 0;
        }
    }
}

}  // namespace

StateDict collect_state_dict(const Value* dict, const TorchHooks& hooks, StorageSource& source, const std::string& path,
                             const std::string& where, const EntryCheck& check) {
    // Pass 1, no data read: every entry is a str key and a float32 or int64 tensor, once; the
    // names and shapes go to `check` (the architecture) before any storage is touched.
    struct Entry {
        std::string name;
        const TensorRef* t;
        bool is_f32;
    };
    std::vector<Entry> entries;
    StateDict shapes;
    for (const auto& [key_value, value] : dict->entries) {
        require(key_value->is(Kind::String),
                where + ": state_dict has a " + std::string(pickle::kind_name(key_value->kind)) + " key, expected str");
        std::string name = key_value->text;
        if (name.rfind("module.", 0) == 0) name = name.substr(7);  // saved from a DataParallel wrapper
        require(TorchHooks::is_tensor(value), where + ": entry '" + name + "' is a " +
                                                  std::string(pickle::kind_name(value->kind)) + ", not a tensor");
        require(!shapes.contains(name), where + ": entry '" + name + "' appears twice");
        const TensorRef& t = hooks.tensors[value->object_index];
        const std::string dtype = hooks.storages[t.storage].type->dtype;
        require(dtype == "float32" || dtype == "int64",
                path + ": entry '" + name + "' has dtype " + dtype + "; only float32 and int64 are supported");
        if (dtype == "float32") {
            Tensor shape_only;
            shape_only.shape = t.sizes;
            shapes.tensors.emplace(name, std::move(shape_only));
        } else {
            shapes.int64s.emplace(name, std::vector<int64_t>{});
            shapes.int64_shapes.emplace(name, t.sizes);
        }
        entries.push_back({std::move(name), &t, dtype == "float32"});
    }
    require(!entries.empty(), where + ": the state_dict has no entries");
    run_entry_check(check, shapes, path);

    // Pass 2: the data, each storage read on first use and dropped after its last.
    StateDict out;
    std::vector<std::string_view> storage_bytes(hooks.storages.size());
    std::vector<bool> storage_loaded(hooks.storages.size(), false);
    std::vector<int> uses_left(hooks.storages.size(), 0);
    std::vector<bool> storage_counted(hooks.storages.size(), false);
    int64_t storage_bytes_read = 0, made_bytes = 0;
    for (const Entry& e : entries) ++uses_left[e.t->storage];
    for (const Entry& e : entries) {
        const std::string& name = e.name;
        const TensorRef& t = *e.t;
        const StorageRef& s = hooks.storages[t.storage];
        const std::string dtype = s.type->dtype;
        const std::string what = path + ": entry '" + name + "'";
        const int64_t numel = checked_numel(t.sizes, what);
        if (!storage_loaded[t.storage]) {
            storage_bytes[t.storage] = source.load(t.storage, what);
            storage_loaded[t.storage] = true;
        }
        const std::string_view bytes = storage_bytes[t.storage];
        const int elem = s.type->element_size;
        if (numel > 0) {
            int64_t last = t.offset;  // largest element index the view touches
            for (size_t d = 0; d < t.sizes.size(); ++d) {
                int64_t span = 0;
                require(!__builtin_mul_overflow(t.sizes[d] - 1, t.strides[d], &span) &&
                            !__builtin_add_overflow(last, span, &last),
                        what + ": view strides overflow");
            }
            const int64_t have = static_cast<int64_t>(bytes.size()) / elem;
            require(last < have && last < s.numel,
                    what + ": view (offset " + std::to_string(t.offset) + ", shape " + shape_to_string(t.sizes) +
                        ") needs " + std::to_string(last + 1) + " elements of storage '" + source.name(t.storage) +
                        "', which has " + std::to_string(std::min(have, s.numel)) + " (truncated?)");
            require(view_is_non_overlapping(t),
                    what + ": view of shape " + shape_to_string(t.sizes) + " with strides " +
                        shape_to_string(t.strides) +
                        " addresses some elements twice (a stride-0 or expanded view); state_dict entries are "
                        "plain tensors: save them with .contiguous()");
        }
        // Bound the bytes made so far by the bytes really read (plus slack for tied weights).
        if (!storage_counted[t.storage]) {
            storage_counted[t.storage] = true;
            storage_bytes_read += static_cast<int64_t>(bytes.size());
        }
        made_bytes += numel * elem;
        require(made_bytes <= storage_bytes_read + kAliasSlackBytes,
                what + ": the entries so far need " + std::to_string(made_bytes) + " bytes but their storages hold " +
                    std::to_string(storage_bytes_read) + ": too many entries share one storage");
        if (dtype == "float32") {
            Tensor tensor(t.sizes);
            gather_view(t, bytes, elem, numel, reinterpret_cast<char*>(tensor.ptr()));
            out.tensors.emplace(name, std::move(tensor));
        } else {
            std::vector<int64_t> values(static_cast<size_t>(numel));
            gather_view(t, bytes, elem, numel, reinterpret_cast<char*>(values.data()));
            out.int64s.emplace(name, std::move(values));
            out.int64_shapes.emplace(name, t.sizes);
        }
        if (--uses_left[t.storage] == 0) {
            storage_bytes[t.storage] = {};
            source.release(t.storage);
        }
    }
    return out;
}

namespace {

// Finds the one `<folder>/data.pkl` of a torch zip and returns `<folder>`.
std::string archive_folder(const ZipArchive& zip) {
    std::string found;
    int count = 0;
    for (const std::string& n : zip.names()) {
        size_t slash = n.find('/');
        if (slash != std::string::npos && n.compare(slash, std::string::npos, "/data.pkl") == 0) {
            found = n.substr(0, slash);
            ++count;
        }
    }
    require(count > 0, zip.path() + ": zip has no '<folder>/data.pkl': not a torch.save checkpoint");
    require(count == 1, zip.path() + ": zip has several '<folder>/data.pkl' entries: ambiguous checkpoint");
    return found;
}

void byteswap_elements(std::string& bytes, int elem) {
    for (size_t i = 0; i + static_cast<size_t>(elem) <= bytes.size(); i += static_cast<size_t>(elem))
        for (int a = 0, b = elem - 1; a < b; ++a, --b) std::swap(bytes[i + a], bytes[i + b]);
}

// Storages are zip entries, read (and byte-swapped for a "big" byteorder) when first used.
class ZipStorages : public StorageSource {
public:
    ZipStorages(const ZipArchive& zip, const TorchHooks& hooks, std::string folder, bool big_endian)
        : zip_(zip), hooks_(hooks), folder_(std::move(folder)), big_endian_(big_endian), bytes_(hooks.storages.size()) {
    }

    std::string_view load(size_t index, const std::string& what) override {
        const std::string entry = name(index);
        require(zip_.contains(entry), what + ": its storage '" + entry + "' is missing from the zip");
        const StorageRef& s = hooks_.storages[index];
        uint64_t needed = 0;
        require(!__builtin_mul_overflow(static_cast<uint64_t>(s.numel), static_cast<uint64_t>(s.type->element_size),
                                        &needed),
                what + ": storage '" + entry + "' declares an implausible element count");
        const uint64_t size = zip_.entry_size(entry);
        require(size == needed, what + ": storage '" + entry + "' is " + std::to_string(size) +
                                    " bytes in the zip, but " + std::to_string(s.numel) + " " + s.type->dtype +
                                    " elements need " + std::to_string(needed));
        bytes_[index] = zip_.read(entry, needed);
        if (big_endian_) byteswap_elements(bytes_[index], hooks_.storages[index].type->element_size);
        return bytes_[index];
    }
    void release(size_t index) override { std::string().swap(bytes_[index]); }
    std::string name(size_t index) const override { return folder_ + "/data/" + hooks_.storages[index].key; }

private:
    const ZipArchive& zip_;
    const TorchHooks& hooks_;
    std::string folder_;
    bool big_endian_;
    std::vector<std::string> bytes_;
};

StateDict read_torch_zip(const std::string& path, const EntryCheck& check) {
    ZipArchive zip(path);
    const std::string folder = archive_folder(zip);
    const std::string pkl_name = folder + "/data.pkl";
    const std::string where = path + ": " + pkl_name;

    bool big_endian = false;
    if (zip.contains(folder + "/byteorder")) {
        std::string order = zip.read(folder + "/byteorder", 64);
        require(order == "little" || order == "big",
                path + ": '" + folder + "/byteorder' is '" + order + "', expected 'little' or 'big'");
        big_endian = order == "big";
    }

    Arena arena;
    TorchHooks hooks(path, PidForm::Zip);
    const Value* root = pickle::read_pickle(zip.read(pkl_name, uint64_t(1) << 30), hooks, arena, where);
    const Value* dict = find_state_dict(root, where);
    ZipStorages storages(zip, hooks, folder, big_endian);
    return collect_state_dict(dict, hooks, storages, path, where, check);
}

// A local file header, or the end-of-central-directory record of an empty archive.
bool is_zip_header(const std::string& head) {
    return head.size() >= 4 && (head.compare(0, 4, "PK\x03\x04") == 0 || head.compare(0, 4, "PK\x05\x06") == 0);
}

std::string read_checkpoint_head(const std::string& path) {
    require_input_file(path, "checkpoint");
    std::ifstream f(path, std::ios::binary);
    require(f.good(), path + ": cannot open checkpoint (missing file or no permission)");
    std::string head(kCheckpointSniffBytes, '\0');
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(f.gcount()));
    return head;
}

}  // namespace
}  // namespace torch_io

CheckpointFormat sniff_checkpoint_format(const std::string& head) {
    if (torch_io::is_zip_header(head)) return CheckpointFormat::TorchZip;
    if (torch_io::legacy_magic_length(head) > 0) return CheckpointFormat::TorchLegacy;
    if (head.size() >= 9 && head[8] == '{') return CheckpointFormat::Safetensors;
    return CheckpointFormat::Unknown;
}

StateDict load_torch_checkpoint(const std::string& path, const EntryCheck& check) {
    const CheckpointFormat format = sniff_checkpoint_format(torch_io::read_checkpoint_head(path));
    StateDict state = torch_io::guard_allocations(path, [&] {
        if (format == CheckpointFormat::TorchLegacy) return torch_io::read_torch_legacy(path, check);
        // Anything else goes to the zip reader, whose error says it is not a zip.
        return torch_io::read_torch_zip(path, check);
    });
    require_finite_entries(state, path);
    return state;
}

}  // namespace offnet
