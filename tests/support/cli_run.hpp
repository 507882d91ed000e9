// What the CLI tests share: a file's bytes, and the offnet tool run with arguments (its stdout and
// stderr to a log file), returning its exit status.
#pragma once
#include <fstream>
#include <sstream>
#include <string>

#include "support/golden.hpp"

namespace offnet::test {

inline std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

// `env` (e.g. "OFFNET_PERTURB=linear") goes before the command.
inline int cli(const std::string& args, const std::string& log, const std::string& env = "") {
    return run_command(env + " " + std::string(OFFNET_CLI) + " " + args + " > " + log + " 2>&1");
}

}  // namespace offnet::test
