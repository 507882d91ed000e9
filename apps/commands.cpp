// The subcommand table: name, one-line summary, usage, description and flags of each.
#include "apps/app_common.hpp"
#include "apps/cli.hpp"

namespace offnet::cli {

const std::vector<Command>& commands() {
    static const std::vector<Command> table = {
        {"devices", "list Vulkan devices with their limits", "[--json]",
         "Lists every Vulkan device: index, name, type, driver, API version, subgroup size, shared\n"
         "memory, max storage buffer range and fp16 support. Use the index or a name substring\n"
         "with --device in other subcommands.",
         {{"json", nullptr, "print JSON instead of a table"}},
         run_devices},
        {"net", "run the network on rgb/sn .npy tensors, write logits .npy",
         "--weights W --rgb rgb.npy --sn sn.npy --out logits.npy [--device DEV]",
         "Runs OFF-Net (spec section 2) on 1x3xHxW float32 inputs (H, W multiples of 32) and writes the\n"
         "1x2x(H/4)x(W/4) float32 logits. The encoder size (b1..b5) is read off the checkpoint.\n"
         "W is a torch.save(state_dict) file of the published training code or a .safetensors file.",
         {{"weights", "W", "checkpoint (.pth zip or .safetensors)", true},
          {"rgb", "FILE", "rgb input, 1x3xHxW float32 .npy in [0, 1]", true},
          {"sn", "FILE", "surface normal input, 1x3xHxW float32 .npy", true},
          {"out", "FILE", "where to write the logits .npy", true},
          device_flag()},
         run_net},
        {"convert", "convert a checkpoint to safetensors", "IN OUT",
         "Reads a PyTorch checkpoint (torch.save of the state_dict, zip format) or a safetensors file,\n"
         "checks it against the OFF-Net architecture and writes it as safetensors.",
         {},
         run_convert},
        {"bench", "benchmark the network (median ms, fps, per-stage GPU time)",
         "[--weights W | --variant b2 --seed S] [--size 1280x704] [--device DEV] [--rounds N] [--json F] [--compare-torch]",
         "Times the recorded forward pass after a warm-up: per-stage GPU timestamps, total wall time\n"
         "(median/min/max), frames per second, parameter count and device memory. Without --weights a\n"
         "seeded random checkpoint of --variant is used. --compare-torch also times PyTorch's eager CPU\n"
         "forward of the same weights (scripts/bench_torch.py, 2 threads) and prints the ratio.",
         {{"weights", "W", "checkpoint; default a seeded random one"},
          {"variant", "bN", "encoder size of the random checkpoint (default b2)"},
          {"seed", "N", "seed of the random checkpoint (default 0)"},
          {"size", "WxH", "network input size (default 1280x704)"},
          device_flag(),
          {"rounds", "N", "timed rounds after the warm-up (default 3)"},
          {"torch-rounds", "N", "timed PyTorch rounds (default 2)"},
          {"compare-torch", nullptr, "also time PyTorch 1.13 eager on the CPU and print the ratio"},
          json_flag()},
         run_bench},
    };
    return table;
}

}  // namespace offnet::cli
