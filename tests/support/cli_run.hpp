// What the CLI tests share: a file's bytes, and the offnet tool run with arguments (its stdout and
// stderr to a log file), returning its exit status.
#pragma once
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

#include "support/golden.hpp"

namespace offnet::test {

inline std::string read_file(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

// For a test about lavapipe itself (its widths, its notes, its child processes): "" where the
// suite already runs on a lavapipe (VK_ICD_FILENAMES naming an lvp manifest, the system's or the
// backport's), else the environment that selects the system's, so that the test checks the same
// thing when the suite runs on SwiftShader.
inline std::string on_lavapipe() {
    const char* icd = std::getenv("VK_ICD_FILENAMES");
    if (icd && std::string(icd).find("lvp") != std::string::npos) return "";
    return std::string("VK_ICD_FILENAMES=") + OFFNET_LAVAPIPE_ICD;  // the machine's manifest (tests/CMakeLists.txt)
}

// `env` (e.g. "OFFNET_PERTURB=linear") goes before the command.
inline int cli(const std::string& args, const std::string& log, const std::string& env = "") {
    return run_command(env + " " + std::string(OFFNET_CLI) + " " + args + " > " + log + " 2>&1");
}

// The tool run again and again into one log: run() gives the exit status, says() whether the last
// run's output holds a text, output() that output (for a failure's message).
class LoggedCli {
public:
    explicit LoggedCli(std::string log) : log_(std::move(log)) {}
    int run(const std::string& args, const std::string& env = "") const { return cli(args, log_, env); }
    bool says(const std::string& text) const { return output().find(text) != std::string::npos; }
    std::string output() const { return read_file(log_); }
    const std::string& log() const { return log_; }

private:
    std::string log_;
};

}  // namespace offnet::test
