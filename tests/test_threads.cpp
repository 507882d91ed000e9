// Two threads on one engine, with the validation layers on: what sequence pipelining does
// (tests/test_sequence_pipelining.cpp), reduced to the runtime's shared parts: the validation
// messenger's callback (called on whichever thread made the call), the pipeline cache, the
// queue mutex and buffer allocation. scripts/ci/tsan.sh runs these under ThreadSanitizer.
#include <gtest/gtest.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "host/ops/gpu_ops.hpp"
#include "offnet/error.hpp"
#include "support/compare.hpp"

using namespace offnet;

namespace {

// Creates (and destroys) a zero-sized buffer: VUID-VkBufferCreateInfo-size-00912, one message.
void make_invalid_buffer(vk::VulkanContext& ctx) {
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = 0;
    bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer b = VK_NULL_HANDLE;
    if (vkCreateBuffer(ctx.device(), &bci, nullptr, &b) == VK_SUCCESS && b) vkDestroyBuffer(ctx.device(), b, nullptr);
}

}  // namespace

TEST(Threads, ValidationMessagesFromTwoThreadsAreAllCollected) {
    vk::VulkanContext& ctx = test::test_gpu().ctx;
    ASSERT_TRUE(ctx.validation_enabled());
    ASSERT_EQ(ctx.validation_message_count(), 0u);
    make_invalid_buffer(ctx);
    const size_t per_call = ctx.validation_message_count();
    ASSERT_GE(per_call, 1u);
    EXPECT_THROW(ctx.throw_if_validation_failed(), Error);

    constexpr int kCalls = 100;
    std::atomic<bool> done{false};
    std::atomic<size_t> polls{0};
    // A third thread reads the count while the messages arrive (the callback appends under
    // the same mutex).
    std::thread reader([&] {
        while (!done.load()) {
            (void)ctx.validation_message_count();
            ++polls;
            std::this_thread::yield();
        }
    });
    auto writer = [&] {
        for (int i = 0; i < kCalls; ++i) make_invalid_buffer(ctx);
    };
    // On a loaded machine the reader may not run before the writers finish: start them once it has.
    while (polls.load() == 0) std::this_thread::yield();
    std::thread a(writer), b(writer);
    a.join();
    b.join();
    done = true;
    reader.join();
    EXPECT_GT(polls.load(), 0u);
    EXPECT_EQ(ctx.validation_message_count(), 2 * kCalls * per_call) << "a message from one thread was lost";
    try {
        ctx.throw_if_validation_failed();
        ADD_FAILURE() << "no error";
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("reported " + std::to_string(2 * kCalls * per_call) + " message(s)"),
                  std::string::npos)
            << std::string(e.what()).substr(0, 200);
    }
    EXPECT_EQ(ctx.validation_message_count(), 0u);
}

TEST(Threads, TwoThreadsRecordSubmitAndWaitOnOneEngine) {
    gpu::Gpu& g = test::test_gpu();
    constexpr int kRounds = 20;
    constexpr int64_t kN = 4096;
    std::vector<std::string> failures(2);
    auto work = [&](int who) {
        try {
            const Tensor a = random_tensor({kN}, 10 + who), b = random_tensor({kN}, 20 + who);
            // Different ops on the two threads: each creates its pipelines in the shared cache.
            const gpu::Elementwise op = who == 0 ? gpu::Elementwise::Add : gpu::Elementwise::Mul;
            for (int r = 0; r < kRounds; ++r) {
                const std::string tag = std::to_string(who);
                auto ga = gpu::upload(g, a, "a" + tag), gb = gpu::upload(g, b, "b" + tag);
                auto y = gpu::empty(g, {kN}, "y" + tag);
                gpu::run_now(g, [&](vk::CommandSequence& s) { gpu::elementwise(s, op, ga, &gb, y); });
                const Tensor got = gpu::download(y);
                for (int64_t i = 0; i < kN; ++i) {
                    const float want = who == 0 ? a.data[i] + b.data[i] : a.data[i] * b.data[i];
                    if (got.data[i] != want) {
                        failures[who] = "round " + std::to_string(r) + " element " + std::to_string(i) + " wrong";
                        return;
                    }
                }
            }
        } catch (const std::exception& e) {
            failures[who] = e.what();
        }
    };
    std::thread t0(work, 0), t1(work, 1);
    t0.join();
    t1.join();
    EXPECT_EQ(failures[0], "");
    EXPECT_EQ(failures[1], "");
    EXPECT_EQ(g.ctx.validation_message_count(), 0u);
}
