// The subcommand table: name, one-line summary, usage, description and flags of each.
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
    };
    return table;
}

}  // namespace offnet::cli
