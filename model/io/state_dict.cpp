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
    char magic[4] = {0, 0, 0, 0};
    f.read(magic, 4);
    require(f.gcount() > 0, path + ": checkpoint file is empty");
    if (f.gcount() == 4 && magic[0] == 'P' && magic[1] == 'K' && magic[2] == 3 && magic[3] == 4)
        return load_torch_checkpoint(path);
    // torch.save before 1.6 (or with _use_new_zipfile_serialization=False) writes a bare pickle.
    require(static_cast<unsigned char>(magic[0]) != 0x80,
            path + ": legacy (pre-1.6, non-zip) torch.save format is not supported; re-save it with "
                   "torch >= 1.6 or convert it to safetensors");
    return load_safetensors(path);
}

}  // namespace offnet
