// offnet net: a network alone, on .npy tensors. The checkpoint says which model it is and so which
// second input it takes: --sn (normals) or --depth.
#include <cstdio>

#include "app_common.hpp"
#include "offnet/file_io.hpp"
#include "offnet/model.hpp"

namespace offnet::cli {

int run_net(const Args& args) {
    require_output_location(args.get("out"), "--out");
    StateDict state = load_weights(args, false);
    const ModelInfo info = identify_model(state);
    const std::string want = info.second_input == SecondInput::Normals ? "sn" : "depth";
    const std::string other = want == "sn" ? "depth" : "sn";
    if (args.has(other))
        throw UsageError(info.name + " takes " + info.second_input_name() + ": give --" + want + ", not --" + other);
    if (!args.has(want)) throw UsageError(info.name + " needs --" + want + " (" + info.second_input_name() + " .npy)");
    const Tensor rgb = load_npy(args.get("rgb")), second = load_npy(args.get(want));
    require_finite(rgb, "--rgb " + args.get("rgb"));
    require_finite(second, "--" + want + " " + args.get(want));
    try {
        info.check_inputs(rgb, second);
    } catch (const Error& e) {
        throw Error("--rgb " + args.get("rgb") + ", --" + want + " " + args.get(want) + ": " + e.what());
    }
    Tensor logits;
    if (wants_cpu(args)) {
        logits = load_cpu_model(state)->forward(rgb, second);
        std::printf("net: %s on the CPU reference\n", info.name.c_str());
    } else {
        Engine engine(device_options(args));
        describe_device(engine.device());
        std::unique_ptr<DeviceModel> net =
            load_device_model(engine, state, static_cast<int>(rgb.shape[3]), static_cast<int>(rgb.shape[2]));
        logits = net->forward(rgb, second);
        double total = 0;
        for (auto& s : net->stage_times()) total += s.ms;
        std::printf("net: %s on %s, %.1f ms on the device\n", info.name.c_str(), engine.device().name.c_str(), total);
    }
    save_npy(args.get("out"), logits);
    std::printf("wrote %s (%s)\n", args.get("out").c_str(), logits.shape_str().c_str());
    return 0;
}

}  // namespace offnet::cli
