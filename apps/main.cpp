// offnet: command line tool. Subcommands live in apps/cmd_<name>.cpp; this file dispatches.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <new>
#include <string>

#include "app_common.hpp"
#include "cli.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/lavapipe_shader_cache.hpp"
#include "offnet/memory_tuning.hpp"
#include "offnet_git_revision.h"  // generated at build time (cmake/git_revision.cmake)
#include "report_json.hpp"

int main(int argc, char** argv) {
    using namespace offnet::cli;
    // Per-frame buffers would otherwise page-fault in again every frame (memory_tuning.hpp);
    // OFFNET_KEEP_FREED_MEMORY=0 leaves glibc's defaults (a smaller resident size).
    const char* keep = std::getenv("OFFNET_KEEP_FREED_MEMORY");
    if (!keep || std::strcmp(keep, "0") != 0) offnet::keep_freed_memory_for_reuse();
    // Before any Vulkan call: lavapipe code compiled at one LP_NATIVE_VECTOR_WIDTH must not be
    // loaded at another (lavapipe_shader_cache.hpp).
    offnet::separate_lavapipe_shader_cache_by_width();
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
        print_main_help(stdout);
        return argc < 2 ? 2 : 0;
    }
    if (!std::strcmp(argv[1], "--version") || !std::strcmp(argv[1], "version")) {
        std::printf("offnet %s (git %s)\n", OFFNET_VERSION, OFFNET_GIT_REVISION);
        return 0;
    }
    const Command* cmd = find_command(argv[1]);
    if (!cmd) {
        std::vector<std::string> names;
        names.reserve(commands().size());
        for (const auto& c : commands()) names.emplace_back(c.name);
        const std::string near = closest_name(argv[1], names);
        std::fprintf(stderr, "offnet: unknown subcommand '%s'%s\n\n", argv[1],
                     near.empty() ? "" : (" (did you mean '" + near + "'?)").c_str());
        print_main_help(stderr);
        return 2;
    }
    try {
        offnet::install_interrupt_handlers(offnet::stop_grace_from_environment());
        check_cpuinfo_stand_in();
        Args args(cmd->name, argc - 2, argv + 2, cmd->flags, cmd->max_positional);
        if (args.help()) {
            print_command_help(*cmd, stdout);
            return 0;
        }
        set_verbosity(args);
        if (args.has("json")) offnet::require_output_location(args.get("json"), "--json");
        const int rc = cmd->run(args);
        // A signal that came while the last output was being written: that file is whole (it was
        // renamed into place complete), but the run was interrupted and says so.
        if (const int sig = offnet::interrupt_signal()) {
            std::fprintf(stderr, "offnet %s: interrupted by %s; the outputs written are complete\n", cmd->name,
                         sig == SIGINT ? "SIGINT" : "SIGTERM");
            return 128 + sig;
        }
        // Results printed to a full disk or a closed pipe are lost results: say so, exit 1.
        if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
            std::fprintf(stderr, "offnet %s: error: cannot write to standard output\n", cmd->name);
            return 1;
        }
        return rc;
    } catch (const UsageError& e) {
        std::fprintf(stderr, "offnet %s: %s\n(see offnet %s --help)\n", cmd->name,
                     offnet::printable(e.what(), true).c_str(), cmd->name);
        return 2;
    } catch (const offnet::InvalidArgument& e) {
        std::fprintf(stderr, "offnet %s: %s\n(see offnet %s --help)\n", cmd->name,
                     offnet::printable(e.what(), true).c_str(), cmd->name);
        return 2;
    } catch (const offnet::DeviceNotFound& e) {
        std::fprintf(stderr, "offnet %s: %s\n", cmd->name, offnet::printable(e.what(), true).c_str());
        return 2;
    } catch (const offnet::Interrupted& e) {
        std::fprintf(
            stderr, "offnet %s: %s; every file written is whole (no partial output is left; records so far are kept)\n",
            cmd->name, offnet::printable(e.what(), true).c_str());
        return 128 + e.signal();
    } catch (const offnet::Error& e) {
        std::fprintf(stderr, "offnet %s: error: %s\n", cmd->name, offnet::printable(e.what(), true).c_str());
        return 1;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "offnet %s: error: out of memory while running the command (a smaller --size?)\n",
                     cmd->name);
        return 1;
    } catch (const std::filesystem::filesystem_error& e) {
        std::fprintf(stderr, "offnet %s: error: %s: %s\n", cmd->name, e.path1().c_str(), e.code().message().c_str());
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "offnet %s: internal error: %s\n", cmd->name, offnet::printable(e.what(), true).c_str());
        return 1;
    }
}
