#include "offnet/checkpoint.hpp"

#include <fstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet {

std::vector<int64_t> StateDict::int64_shape(const std::string& name) const {
    auto values = int64s.find(name);
    require(values != int64s.end(), "state dict has no int64 entry '" + name + "'");
    auto shape = int64_shapes.find(name);
    if (shape != int64_shapes.end()) return shape->second;
    if (values->second.size() == 1) return {};
    return {static_cast<int64_t>(values->second.size())};
}

void require_finite_entries(const StateDict& state, const std::string& path) {
    for (const auto& [name, t] : state.tensors) require_finite(t, path + ": entry '" + name + "'");
}

void run_entry_check(const EntryCheck& check, const StateDict& shapes, const std::string& path) {
    if (!check) return;
    try {
        check(shapes);
    } catch (const InvalidArgument&) {
        throw;
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());
    }
}

StateDict load_checkpoint(const std::string& path, const EntryCheck& check) {
    require_input_file(path, "checkpoint");
    std::ifstream f(path, std::ios::binary);
    require(f.good(), path + ": cannot open checkpoint (missing file or no permission)");
    std::string head(kCheckpointSniffBytes, '\0');
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(f.gcount()));
    require(!head.empty(), path + ": checkpoint file is empty");
    switch (sniff_checkpoint_format(head)) {
        case CheckpointFormat::Safetensors: return load_safetensors(path, check);
        case CheckpointFormat::TorchZip:
        case CheckpointFormat::TorchLegacy: return load_torch_checkpoint(path, check);
        case CheckpointFormat::Unknown: break;
    }
    throw Error(path + ": not a checkpoint: expected a torch.save zip (starts with 'PK'), a legacy torch.save "
                       "file (a pickled magic number) or safetensors (a header length, then '{')");
}

}  // namespace offnet
