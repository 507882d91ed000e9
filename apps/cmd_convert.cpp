// offnet convert: any supported checkpoint (torch zip, legacy torch, safetensors) of any known
// model -> safetensors (the engine's own format).
#include <cstdio>

#include "app_common.hpp"
#include "offnet/file_io.hpp"
#include "offnet/model.hpp"

namespace offnet::cli {

int run_convert(const Args& args) {
    const auto& pos = args.positional();
    if (pos.size() != 2) throw UsageError("expected two arguments: IN OUT");
    require_output_location(pos[1], "OUT");
    StateDict state = load_checkpoint(pos[0], [](const StateDict& shapes) { identify_model(shapes); });
    const ModelInfo info = identify_model(state);  // validates the entries
    save_safetensors(pos[1], state);
    std::printf("converted %s -> %s (%s, %zu entries, %lld parameters)\n", pos[0].c_str(), pos[1].c_str(),
                info.name.c_str(), state.size(), static_cast<long long>(info.parameters));
    return 0;
}

}  // namespace offnet::cli
