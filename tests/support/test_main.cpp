// Test main: validation layers are always on; the shared GPU context is created once.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include "offnet/network.hpp"
#include "support/compare.hpp"

namespace offnet::test {

Engine& test_engine() {
    static std::unique_ptr<Engine> engine = [] {
        DeviceOptions opt;
        opt.validation = true;
        if (const char* d = std::getenv("OFFNET_TEST_DEVICE")) opt.selector = d;
        return std::make_unique<Engine>(opt);
    }();
    return *engine;
}

gpu::Gpu& test_gpu() { return test_engine().gpu(); }

}  // namespace offnet::test

int main(int argc, char** argv) {
    setenv("OFFNET_VALIDATE", "1", 1);
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
