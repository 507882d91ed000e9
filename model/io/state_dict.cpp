#include "offnet/checkpoint.hpp"

#include <fstream>

#include "offnet/error.hpp"

namespace offnet {

std::vector<int64_t> StateDict::int64_shape(const std::string& name) const {
    auto values = int64s.find(name);
    require(values != int64s.end(), "state dict has no int64 entry '" + name + "'");
    auto shape = int64_shapes.find(name);
    if (shape != int64_shapes.end()) return shape->second;
    if (values->second.size() == 1) return {};
    return {static_cast<int64_t>(values->second.size())};
}

StateDict load_checkpoint(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    require(f.good(), path + ": cannot open checkpoint (missing file or no permission)");
    std::string head(kCheckpointSniffBytes, '\0');
    f.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(f.gcount()));
    require(!head.empty(), path + ": checkpoint file is empty");
    if (sniff_checkpoint_format(head) == CheckpointFormat::Safetensors) return load_safetensors(path);
    return load_torch_checkpoint(path);
}

}  // namespace offnet
