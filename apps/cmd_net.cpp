// offnet net: the network alone, on .npy tensors.
#include <cstdio>

#include "apps/app_common.hpp"
#include "offnet/network.hpp"

namespace offnet::cli {

int run_net(const Args& args) {
    StateDict state = load_weights(args, false);
    Tensor rgb = load_npy(args.get("rgb")), sn = load_npy(args.get("sn"));
    check_network_inputs(rgb, sn);
    Tensor logits;
    if (wants_cpu(args)) {
        CpuNetwork net(state);
        logits = net.forward(rgb, sn);
        std::printf("net: %s on the CPU reference\n", net.config().variant.c_str());
    } else {
        Engine engine(device_options(args));
        GpuNetwork net(engine, state, static_cast<int>(rgb.shape[3]), static_cast<int>(rgb.shape[2]));
        logits = net.forward(rgb, sn);
        double total = 0;
        for (auto& s : net.stage_times()) total += s.ms;
        std::printf("net: %s on %s, %.1f ms on the device\n", net.config().variant.c_str(), engine.device().name.c_str(),
                    total);
    }
    save_npy(args.get("out"), logits);
    std::printf("wrote %s (%s)\n", args.get("out").c_str(), logits.shape_str().c_str());
    return 0;
}

}  // namespace offnet::cli
