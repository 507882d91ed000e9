// Checkpoint loading: PyTorch checkpoints, in the zip format (torch.save >= 1.6) or the legacy one
// (torch < 1.6, or `_use_new_zipfile_serialization=False`), and safetensors files, read into a
// plain name -> tensor map. Nothing in a checkpoint is ever executed: the pickles inside a torch
// file are interpreted by a small allow-listed reader, never by Python.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct StateDict {
    // float32 entries (weights, biases, running statistics).
    std::map<std::string, Tensor> tensors;
    // int64 entries (e.g. `*.num_batches_tracked`), flattened in C order.
    std::map<std::string, std::vector<int64_t>> int64s;
    // Shape of each int64 entry (a 0-dim scalar has an empty shape). An entry missing here is
    // taken as a scalar when it has one value, as 1-D otherwise.
    std::map<std::string, std::vector<int64_t>> int64_shapes;

    bool contains(const std::string& name) const { return tensors.count(name) || int64s.count(name); }
    size_t size() const { return tensors.size() + int64s.size(); }
    // Shape of an int64 entry, following the rule above.
    std::vector<int64_t> int64_shape(const std::string& name) const;
};

// Called by the loaders once every entry's name, dtype and shape is known and before any entry's
// data is read: `shapes` holds the float32 entries as Tensors with their shape and NO data (empty
// `data`), the int64 entries with their shapes in int64_shapes and no values. It throws to refuse
// the file (e.g. identify_model: a checkpoint of no known architecture is refused before its
// gigabytes are copied); the loader prefixes the file's path to the message.
using EntryCheck = std::function<void(const StateDict& shapes)>;

// A torch.save file, either format (sniffed from its first bytes):
//  - zip: `<folder>/data.pkl` + `<folder>/data/<key>` storages;
//  - legacy: back-to-back pickles (magic number, protocol version 1001, sys_info, the object, the
//    list of storage keys), then each storage as its int64 element count and raw bytes. Only files
//    written on little-endian machines are read; storage views (torch < 0.4) are refused.
// Accepts a plain state_dict or one wrapped as {"state_dict" | "model" | "net" | "model_state_dict":
// ...}; a DataParallel `module.` prefix is stripped. Entries must be float32 or int64.
StateDict load_torch_checkpoint(const std::string& path, const EntryCheck& check = nullptr);

// safetensors: u64 LE header length, JSON header, raw little-endian data. F32 and I64 only.
StateDict load_safetensors(const std::string& path, const EntryCheck& check = nullptr);
void save_safetensors(const std::string& path, const StateDict& state);
// The zip format of torch.save (>= 1.6): an OrderedDict of contiguous CPU tensors, which
// `torch.load` + `load_state_dict` of the published code read. At most 4 GiB (plain zip).
void save_torch_checkpoint(const std::string& path, const StateDict& state);
// By the name's ending: .safetensors -> save_safetensors; .pth, .pt or .ckpt -> save_torch_checkpoint;
// anything else is an InvalidArgument naming the endings (require_checkpoint_output_name).
void save_checkpoint(const std::string& path, const StateDict& state);
void require_checkpoint_output_name(const std::string& path);

enum class CheckpointFormat { TorchZip, TorchLegacy, Safetensors, Unknown };
// How many leading bytes of a file sniff_checkpoint_format needs (fewer where the file is shorter).
constexpr size_t kCheckpointSniffBytes = 24;
// The format from a file's first bytes: zip magic -> TorchZip; a pickle of the legacy magic number
// 0x1950a86a20f9469cfc6c (protocol 2 as torch writes it, or 3-5) -> TorchLegacy; a u64 header
// length followed by '{' (the format requires the header to start with it) -> Safetensors; else
// Unknown. Each test is a real magic number, so no byte of a header length can be taken for another.
CheckpointFormat sniff_checkpoint_format(const std::string& head);

// Throws Error naming the file, the entry and the index of the first NaN or inf in a float entry.
// Every loader above calls it: a non-finite weight is a damaged checkpoint.
void require_finite_entries(const StateDict& state, const std::string& path);

// Picks the reader with sniff_checkpoint_format.
StateDict load_checkpoint(const std::string& path, const EntryCheck& check = nullptr);

// Runs `check` on `shapes`, prefixing `path` to the message of an Error it throws.
void run_entry_check(const EntryCheck& check, const StateDict& shapes, const std::string& path);

}  // namespace offnet
OFFNET_PUBLIC_END
