// PyTorch zip checkpoints. torch.save (>= 1.6) writes a zip holding `<folder>/data.pkl`, a pickle of
// the object graph in which every tensor is a call `_rebuild_tensor_v2(storage, offset, size,
// stride, ...)` and every storage is a persistent id ('storage', torch.FloatStorage, key, device,
// numel) whose bytes are the zip entry `<folder>/data/<key>`. We interpret that pickle with an
// allow-list: only the handful of globals torch uses for tensors are accepted, nothing is called.
#include <algorithm>
#include <cstring>
#include <new>
#include <unordered_map>

#include "model/io/pickle_reader.hpp"
#include "model/io/zip_archive.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"

namespace offnet {

// Entry bytes are copied straight into host floats/int64s.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "little-endian host assumed");

namespace {

using pickle::Arena;
using pickle::Kind;
using pickle::Value;

struct StorageType {
    const char* storage_name;  // torch.<name>
    const char* dtype;         // torch dtype name, for messages
    int element_size;
};

// Every legacy typed-storage class torch pickles; only float32 and int64 can become entries, the
// others are accepted by the reader so that the error can name the entry and its dtype.
constexpr StorageType kStorageTypes[] = {
    {"FloatStorage", "float32", 4},        {"LongStorage", "int64", 8},
    {"DoubleStorage", "float64", 8},       {"HalfStorage", "float16", 2},
    {"BFloat16Storage", "bfloat16", 2},    {"IntStorage", "int32", 4},
    {"ShortStorage", "int16", 2},          {"CharStorage", "int8", 1},
    {"ByteStorage", "uint8", 1},           {"BoolStorage", "bool", 1},
    {"ComplexFloatStorage", "complex64", 8}, {"ComplexDoubleStorage", "complex128", 16},
};

const StorageType* storage_type(const std::string& name) {
    for (const auto& t : kStorageTypes)
        if (name == t.storage_name) return &t;
    return nullptr;
}

constexpr const char* kDtypeNames[] = {"float32", "float", "float64", "double", "float16", "half",
                                       "bfloat16", "int64", "long", "int32", "int", "int16",
                                       "short", "int8", "uint8", "bool"};

struct StorageRef {
    const StorageType* type;
    std::string key;  // zip entry `<folder>/data/<key>`
    int64_t numel;    // as declared in the persistent id
};

struct TensorRef {
    size_t storage;  // index into storages
    int64_t offset;
    std::vector<int64_t> sizes, strides;
};

class TorchHooks : public pickle::PickleHooks {
public:
    explicit TorchHooks(std::string where) : where_(std::move(where)) {}

    std::vector<StorageRef> storages;
    std::vector<TensorRef> tensors;

    Value* global(Arena& arena, const std::string& module, const std::string& name) override {
        bool allowed = (module == "collections" && name == "OrderedDict") ||
                       (module == "torch._utils" &&
                        (name == "_rebuild_tensor_v2" || name == "_rebuild_parameter" ||
                         name == "_rebuild_parameter_with_state")) ||
                       (module == "torch" && (storage_type(name) || is_dtype_name(name)));
        if (!allowed) {
            const std::string hint =
                " (only tensors, OrderedDicts and plain values can be loaded, not a whole pickled "
                "nn.Module or other Python object: save model.state_dict() instead)";
            throw Error("forbidden global '" + module + " " + name + "' in " + where_ +
                        ": it was not executed" + hint);
        }
        Value* g = arena.make(Kind::Global);
        g->text = module;
        g->name = name;
        return g;
    }

    Value* reduce(Arena& arena, Value* callable, Value* args) override {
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

    Value* persistent_load(Arena& arena, Value* pid) override {
        const auto& p = pid->items;
        require(pid->is(Kind::Tuple) && p.size() == 5 && p[0]->is(Kind::String) && p[0]->text == "storage",
                where_ + ": unsupported persistent id (expected ('storage', type, key, device, numel))");
        require(p[1]->is(Kind::Global) && storage_type(p[1]->name),
                where_ + ": persistent id has no storage type");
        require(p[2]->is(Kind::String), where_ + ": storage key is not a string");
        require(p[4]->is(Kind::Int) && p[4]->integer >= 0, where_ + ": storage '" + p[2]->text +
                                                               "' has a bad element count");
        const StorageType* type = storage_type(p[1]->name);
        // Views of one tensor share a storage: resolve the key once.
        auto [it, added] = storage_index_.emplace(p[2]->text, storages.size());
        const size_t index = it->second;
        if (added) {
            storages.push_back({type, p[2]->text, p[4]->integer});
        } else {
            require(storages[index].type == type, where_ + ": storage '" + p[2]->text +
                                                      "' is used with two different dtypes");
        }
        Value* v = arena.make(Kind::Object);
        v->name = "storage";
        v->object_index = index;
        return v;
    }

    void build(Value* object, Value*) override {
        // A state_dict is an OrderedDict carrying a `_metadata` attribute (module versions), and a
        // Parameter may carry extra attributes; neither matters for the values.
        require(object->is(Kind::Dict) || is_tensor(object),
                where_ + ": pickle sets attributes (BUILD) on a " + pickle::kind_name(object->kind) +
                    ", expected a dict or tensor");
    }

    static bool is_tensor(const Value* v) { return v->is(Kind::Object) && v->name == "tensor"; }

private:
    static bool is_dtype_name(const std::string& name) {
        for (const char* d : kDtypeNames)
            if (name == d) return true;
        return false;
    }

    std::vector<int64_t> int_tuple(const Value* v, const char* what) const {
        require(v->is(Kind::Tuple), where_ + ": tensor " + what + " is not a tuple");
        std::vector<int64_t> out;
        for (const Value* x : v->items) {
            require(x->is(Kind::Int) && x->integer >= 0,
                    where_ + ": tensor " + what + " has a non-integer or negative element");
            out.push_back(x->integer);
        }
        return out;
    }

    Value* rebuild_tensor(Arena& arena, const std::vector<Value*>& a) {
        // (storage, storage_offset, size, stride, requires_grad, backward_hooks[, metadata])
        require(a.size() == 6 || a.size() == 7, where_ + ": _rebuild_tensor_v2 with " +
                                                    std::to_string(a.size()) + " arguments, expected 6 or 7");
        require(a[0]->is(Kind::Object) && a[0]->name == "storage",
                where_ + ": _rebuild_tensor_v2 without a storage");
        require(a[1]->is(Kind::Int) && a[1]->integer >= 0, where_ + ": tensor has a bad storage offset");
        TensorRef t{a[0]->object_index, a[1]->integer, int_tuple(a[2], "size"), int_tuple(a[3], "stride")};
        require(t.sizes.size() == t.strides.size(), where_ + ": tensor size and stride differ in rank");
        tensors.push_back(std::move(t));
        Value* v = arena.make(Kind::Object);
        v->name = "tensor";
        v->object_index = tensors.size() - 1;
        return v;
    }

    std::string where_;
    std::unordered_map<std::string, size_t> storage_index_;  // storage key -> index in storages
};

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

// The state_dict inside the pickled root: the root itself, or one level or two of
// {"state_dict" | "model" | "net" | "model_state_dict": ...}.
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

int64_t checked_numel(const std::vector<int64_t>& sizes, const std::string& what) {
    int64_t n = 1;
    for (int64_t s : sizes) {
        require(!__builtin_mul_overflow(n, s, &n) && n <= (int64_t(1) << 32),
                what + ": tensor of shape " + shape_to_string(sizes) + " is implausibly large");
    }
    return n;
}

// Copies the (possibly strided) view out of its storage bytes into `dst`, in C order.
void gather_view(const TensorRef& t, const std::string& storage, int elem, int64_t numel, char* dst) {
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

void byteswap_elements(std::string& bytes, int elem) {
    for (size_t i = 0; i + static_cast<size_t>(elem) <= bytes.size(); i += static_cast<size_t>(elem))
        for (int a = 0, b = elem - 1; a < b; ++a, --b) std::swap(bytes[i + a], bytes[i + b]);
}

StateDict read_torch_zip(const std::string& path) {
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
    TorchHooks hooks(path);
    const Value* root = pickle::read_pickle(zip.read(pkl_name, uint64_t(1) << 30), hooks, arena, where);
    const Value* dict = find_state_dict(root, where);

    StateDict out;
    std::vector<std::string> storage_bytes(hooks.storages.size());
    std::vector<bool> storage_loaded(hooks.storages.size(), false);
    // Entries left that use each storage, so its bytes can be dropped after the last one.
    std::vector<int> uses_left(hooks.storages.size(), 0);
    for (const auto& kv : dict->entries)
        if (TorchHooks::is_tensor(kv.second)) ++uses_left[hooks.tensors[kv.second->object_index].storage];
    for (const auto& [key_value, value] : dict->entries) {
        require(key_value->is(Kind::String), where + ": state_dict has a " +
                                                 std::string(pickle::kind_name(key_value->kind)) + " key, expected str");
        std::string name = key_value->text;
        if (name.rfind("module.", 0) == 0) name = name.substr(7);  // saved from a DataParallel wrapper
        require(TorchHooks::is_tensor(value), where + ": entry '" + name + "' is a " +
                                                  std::string(pickle::kind_name(value->kind)) + ", not a tensor");
        require(!out.contains(name), where + ": entry '" + name + "' appears twice");

        const TensorRef& t = hooks.tensors[value->object_index];
        const StorageRef& s = hooks.storages[t.storage];
        const std::string dtype = s.type->dtype;
        require(dtype == "float32" || dtype == "int64",
                path + ": entry '" + name + "' has dtype " + dtype + "; only float32 and int64 are supported");

        const std::string what = path + ": entry '" + name + "'";
        const int64_t numel = checked_numel(t.sizes, what);
        const std::string entry = folder + "/data/" + s.key;
        if (!storage_loaded[t.storage]) {
            require(zip.contains(entry), what + ": its storage '" + entry + "' is missing from the zip");
            storage_bytes[t.storage] = zip.read(entry);
            if (big_endian) byteswap_elements(storage_bytes[t.storage], s.type->element_size);
            storage_loaded[t.storage] = true;
        }
        const std::string& bytes = storage_bytes[t.storage];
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
                        ") needs " + std::to_string(last + 1) + " elements of storage '" + entry + "', which has " +
                        std::to_string(std::min(have, s.numel)) + " (truncated?)");
        }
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
        if (--uses_left[t.storage] == 0) std::string().swap(storage_bytes[t.storage]);
    }
    require(out.size() > 0, where + ": the state_dict has no entries");
    return out;
}

}  // namespace

StateDict load_torch_checkpoint(const std::string& path) {
    try {
        return read_torch_zip(path);
    } catch (const std::bad_alloc&) {
        throw Error(path + ": out of memory while reading the checkpoint (corrupt sizes?)");
    } catch (const std::length_error&) {
        throw Error(path + ": implausible sizes in the checkpoint");
    }
}

}  // namespace offnet
