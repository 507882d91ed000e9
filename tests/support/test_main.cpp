// Test main: validation layers are always on; the shared GPU context is created once.
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include "support/compare.hpp"

namespace offnet::test {

gpu::Gpu& test_gpu() {
    static std::unique_ptr<gpu::Gpu> gpu = [] {
        DeviceOptions opt;
        opt.validation = true;
        if (const char* d = std::getenv("OFFNET_TEST_DEVICE")) opt.selector = d;
        return std::make_unique<gpu::Gpu>(opt);
    }();
    return *gpu;
}

}  // namespace offnet::test

int main(int argc, char** argv) {
    setenv("OFFNET_VALIDATE", "1", 1);
    ::testing::InitGoogleTest(&argc, argv);
    return RUN_ALL_TESTS();
}
