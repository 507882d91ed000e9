// offnet convert: any supported checkpoint -> safetensors (the engine's own format).
#include <cstdio>

#include "apps/app_common.hpp"
#include "offnet/net_config.hpp"

namespace offnet::cli {

int run_convert(const Args& args) {
    const auto& pos = args.positional();
    if (pos.size() != 2) throw UsageError("expected two arguments: IN OUT");
    StateDict state = load_checkpoint(pos[0]);
    NetConfig cfg = derive_net_config(state);
    validate_state_dict(state, cfg);
    save_safetensors(pos[1], state);
    std::printf("converted %s -> %s (OFF-Net MiT-%s, %zu entries, %lld parameters)\n", pos[0].c_str(), pos[1].c_str(),
                cfg.variant.c_str(), state.size(), static_cast<long long>(count_parameters(state)));
    return 0;
}

}  // namespace offnet::cli
