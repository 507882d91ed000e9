// Checkpoint loading: PyTorch zip checkpoints (torch.save >= 1.6) and safetensors files, read into
// a plain name -> tensor map. Nothing in a checkpoint is ever executed: the pickle inside a torch
// file is interpreted by a small allow-listed reader, never by Python.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "offnet/tensor.hpp"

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

// PyTorch zip checkpoint: `<folder>/data.pkl` + `<folder>/data/<key>` storages. Accepts a plain
// state_dict or one wrapped as {"state_dict" | "model" | "net" | "model_state_dict": ...}; a
// DataParallel `module.` prefix is stripped. Entries must be float32 or int64.
StateDict load_torch_checkpoint(const std::string& path);

// safetensors: u64 LE header length, JSON header, raw little-endian data. F32 and I64 only.
StateDict load_safetensors(const std::string& path);
void save_safetensors(const std::string& path, const StateDict& state);

// Picks the reader from the file's first bytes: zip magic -> torch, otherwise safetensors.
StateDict load_checkpoint(const std::string& path);

}  // namespace offnet
