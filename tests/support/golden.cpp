#include "support/golden.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace offnet::test {

int run_command(const std::string& cmd) {
    int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

bool python_torch_available() {
    static int ok = run_command(std::string(OFFNET_PYTHON) + " -c 'import torch' >/dev/null 2>&1") == 0 ? 1 : 0;
    return ok == 1;
}

std::string net_golden(const std::string& variant, int width, int height, int seed, bool stages) {
    namespace fs = std::filesystem;
    const std::string dir = std::string(OFFNET_BINARY_DIR) + "/golden/" + variant + "_" + std::to_string(width) + "x" +
                            std::to_string(height) + "_s" + std::to_string(seed);
    if (fs::exists(dir + "/complete")) return dir;
    fs::create_directories(dir);
    const std::string cmd = std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/make_net_golden.py --variant " +
                            variant + " --width " + std::to_string(width) + " --height " + std::to_string(height) +
                            " --seed " + std::to_string(seed) + " --out " + dir + (stages ? " --stages" : "") +
                            " > " + dir + "/log.txt 2>&1 && touch " + dir + "/complete";
    EXPECT_EQ(run_command(cmd), 0) << "golden script failed: " << cmd;
    return dir;
}

}  // namespace offnet::test
