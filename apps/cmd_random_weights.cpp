// offnet random-weights: a seeded random checkpoint of a known architecture, to try the tool, time
// it or check a driver before trained weights are at hand. The masks it makes mean nothing.
#include <cstdio>

#include "app_common.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/file_io.hpp"
#include "offnet/model.hpp"

namespace offnet::cli {

int run_random_weights(const Args& args) {
    const std::string arch = architecture_name(args.get("model"), "--model");
    const std::string out = args.get("out");
    require_output_location(out, "--out");
    require_checkpoint_output_name(out);
    const int seed = args.get_int("seed", 0, 0, 2147483647);
    const StateDict state = random_model_state(arch, static_cast<uint32_t>(seed));
    const ModelInfo info = identify_model(state);
    save_checkpoint(out, state);
    std::printf("wrote %s: random %s (seed %d, %zu entries, %lld parameters)\n", out.c_str(), info.name.c_str(), seed,
                state.size(), static_cast<long long>(info.parameters));
    note("note: random weights make meaningless masks; they are for trying the tool, timing it and checking a "
         "driver\n");
    return 0;
}

}  // namespace offnet::cli
