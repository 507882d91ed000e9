// Test main: validation layers are always on; the shared GPU context is created once, and
// destroyed before main returns so that what the validation layers report at its
// vkDestroyDevice (objects a test leaked) fails the run instead of going unseen.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>

#include "host/vk/context.hpp"
#include "model/net/engine_gpu.hpp"
#include "offnet/lavapipe_shader_cache.hpp"
#include "offnet/network.hpp"
#include "support/compare.hpp"

namespace offnet::test {
namespace {
std::unique_ptr<Engine>& engine_slot() {
    static std::unique_ptr<Engine> engine;
    return engine;
}
}  // namespace

Engine& test_engine() {
    static std::mutex mutex;  // tests may call it from two threads first
    std::lock_guard<std::mutex> lock(mutex);
    std::unique_ptr<Engine>& engine = engine_slot();
    if (!engine) {
        DeviceOptions opt;
        opt.validation = true;
        if (const char* d = std::getenv("OFFNET_TEST_DEVICE")) opt.selector = d;
        engine = std::make_unique<Engine>(opt);
    }
    return *engine;
}

gpu::Gpu& test_gpu() { return engine_gpu(test_engine()); }

}  // namespace offnet::test

int main(int argc, char** argv) {
    setenv("OFFNET_VALIDATE", "1", 1);
    // The suite runs at LP_NATIVE_VECTOR_WIDTH 128, 256 and 512: each width's own compiled code.
    offnet::separate_lavapipe_shader_cache_by_width();
    ::testing::InitGoogleTest(&argc, argv);
    int rc = RUN_ALL_TESTS();
    offnet::test::engine_slot().reset();
    const auto leaks = offnet::vk::VulkanContext::take_teardown_validation_messages();
    if (!leaks.empty()) {
        std::fprintf(stderr, "Vulkan validation at device teardown reported %zu message(s) (leaked objects?):\n",
                     leaks.size());
        for (const auto& m : leaks) std::fprintf(stderr, "  %s\n", m.c_str());
        rc = 1;
    }
    return rc;
}
