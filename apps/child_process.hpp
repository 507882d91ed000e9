// Runs this program again as a child process (validate --all-devices runs each device
// configuration in its own: LP_NATIVE_VECTOR_WIDTH is read once, when lavapipe loads, and a driver
// that crashes or hangs takes down only its own configuration).
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace offnet::cli {

struct ChildResult {
    int exit_code = -1;      // the child's exit status; -1 if it did not exit normally
    int signal = 0;          // the signal that ended it, 0 if none
    bool timed_out = false;  // killed after timeout_s
    double seconds = 0;      // wall time
};

// /proc/self/exe with `args` (argv[1..]), the environment plus `env` (set or replaced), stdout and
// stderr to `log_path`. SIGKILLed after `timeout_s` seconds (0: no limit). An Error if it cannot start.
ChildResult run_self(const std::vector<std::string>& args, const std::vector<std::pair<std::string, std::string>>& env,
                     const std::string& log_path, double timeout_s);

}  // namespace offnet::cli
