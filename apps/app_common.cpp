#include "apps/app_common.hpp"

#include <cstdlib>

#include "offnet/network.hpp"

namespace offnet::cli {

StateDict load_weights(const Args& args, bool allow_random) {
    if (args.has("weights")) return load_checkpoint(args.get("weights"));
    if (!allow_random) throw UsageError("missing required flag --weights");
    NetConfig cfg = net_config_for_variant(args.get("variant", "b2"));
    return random_state_dict(cfg, static_cast<uint32_t>(args.get_int("seed", 0)));
}

bool wants_cpu(const Args& args) { return args.get("device") == "cpu"; }

DeviceOptions device_options(const Args& args) {
    DeviceOptions opt;
    opt.selector = args.get("device");
    return opt;
}

std::string repo_dir() {
    if (const char* h = std::getenv("OFFNET_HOME")) return h;
    return OFFNET_SOURCE_DIR;
}

FrameResults run_frame_pipeline(const Args& args, const FrameConfig& config, const FrameInputs& inputs,
                                std::string& where) {
    if (wants_cpu(args) || args.has("cpu")) {
        where = "CPU reference";
        return CpuFramePipeline(config).run(inputs);
    }
    Engine engine(device_options(args));
    where = engine.device().name;
    return FramePipeline(engine, config).run(inputs);
}

FlagSpec device_flag() {
    return {"device", "DEV", "Vulkan device: index or name substring (offnet devices), or cpu for the CPU reference"};
}
FlagSpec json_flag() { return {"json", "FILE", "also write the figures as JSON to FILE"}; }

}  // namespace offnet::cli
