// The Vulkan runtime itself: device listing, validation messages becoming errors, barriers
// derived from buffer accesses, large-tensor chunking, clear errors on bad use.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "host/ops/gpu_ops.hpp"
#include "host/vk/vk_check.hpp"
#include "offnet/error.hpp"
#include "offnet/lavapipe_shader_cache.hpp"
#include "offnet/memory_tuning.hpp"
#include "reference/ops/ref_ops.hpp"
#include "support/compare.hpp"

using namespace offnet;

TEST(Runtime, ListsLavapipeWithRealLimits) {
    auto devices = list_devices();
    ASSERT_FALSE(devices.empty());
    bool found = false;
    for (const auto& d : devices) {
        EXPECT_GT(d.subgroup_size, 0u);
        EXPECT_GT(d.max_storage_buffer_range, 0u);
        if (d.name.find("llvmpipe") != std::string::npos) {
            found = true;
            EXPECT_EQ(d.type, "cpu");
            // OFFNET_DEVICE_LIMITS=minimum (a CI stage) lists the clamped limits.
            EXPECT_EQ(d.max_shared_memory_bytes, d.limits == "minimum" ? 16384u : 32768u);
            EXPECT_EQ(d.max_storage_buffer_range, 134217728u);
        }
    }
    if (!found) GTEST_SKIP() << "no lavapipe device here";
}

// DeviceOptions::limits = "minimum": the engine sees Vulkan 1.1's required limits and no optional
// feature, whatever the device offers; an unknown mode is an error that names it.
TEST(Runtime, MinimumLimitsClampWhatTheEngineSees) {
    DeviceOptions o;
    o.validation = true;
    o.limits = "minimum";
    vk::VulkanContext ctx(o);
    const auto& lim = ctx.properties().limits;
    EXPECT_LE(lim.maxTexelBufferElements, 65536u);
    EXPECT_LE(lim.maxStorageBufferRange, 1u << 27);
    EXPECT_LE(lim.maxComputeSharedMemorySize, 16384u);
    EXPECT_LE(lim.maxComputeWorkGroupInvocations, 128u);
    EXPECT_LE(lim.maxComputeWorkGroupSize[0], 128u);
    EXPECT_LE(lim.maxComputeWorkGroupSize[2], 64u);
    EXPECT_LE(lim.maxPushConstantsSize, 128u);
    EXPECT_EQ(ctx.info().limits, "minimum");
    EXPECT_FALSE(ctx.info().int64);
    EXPECT_FALSE(ctx.info().fp16_storage);
    EXPECT_FALSE(ctx.info().fp16_arithmetic);
    EXPECT_EQ(ctx.info().max_texel_buffer_elements, lim.maxTexelBufferElements);
    o.limits = "smallest";
    try {
        vk::VulkanContext bad(o);
        ADD_FAILURE() << "an unknown limits mode was accepted";
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("'smallest'"), std::string::npos) << e.what();
    }
}

// A binding past the texel limit runs in the storage-buffer form (`_ssbo`), which
// KernelTuning::input_binding can also force; forcing texel views past the limit is an error.
TEST(Runtime, InputsPastTheTexelLimitTakeStorageBuffers) {
    DeviceOptions o;
    o.validation = true;
    o.limits = "minimum";
    gpu::Gpu g(o);
    const int64_t rows = 65536 / 16 + 3, cols = 64;  // 16 texels a row: past 65536 texels
    Tensor x({rows, cols}), w({cols, cols});
    for (int64_t i = 0; i < x.numel(); ++i) x.data[i] = float(i % 7) - 3.0f;
    for (int64_t i = 0; i < w.numel(); ++i) w.data[i] = float(i % 5) * 0.25f - 0.5f;
    auto xd = gpu::upload(g, x, "x");
    auto wt = gpu::upload(g, gpu::linear_weight_layout(w), "wt");
    auto y = gpu::empty(g, {rows, cols}, "y");
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    gpu::linear(seq, xd, wt, nullptr, nullptr, y, false);
    seq.end();
    seq.submit_and_wait();
    EXPECT_NE(seq.dispatched_variants_str().find("_ssbo"), std::string::npos) << seq.dispatched_variants_str();
    const Tensor want = ref::linear(x, w, nullptr, nullptr, false);
    const Tensor got = gpu::download(y);
    double worst = 0;
    for (int64_t i = 0; i < want.numel(); ++i) worst = std::max(worst, double(std::abs(got.data[i] - want.data[i])));
    EXPECT_LT(worst, 1e-4);  // small integers and quarters: every product exact, sums of 64 terms
    KernelTuning texel;
    texel.input_binding = "texel";
    seq.set_tuning(texel);
    seq.begin();
    EXPECT_THROW(gpu::linear(seq, xd, wt, nullptr, nullptr, y, false), Error);
}

TEST(Runtime, ValidationIsOnInTests) { EXPECT_TRUE(test::test_gpu().ctx.validation_enabled()); }

TEST(Runtime, ValidationMessageBecomesError) {
    auto& ctx = test::test_gpu().ctx;
    // A zero-sized buffer violates VUID-VkBufferCreateInfo-size-00912.
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = 0;
    bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer b = VK_NULL_HANDLE;
    VkResult r = vkCreateBuffer(ctx.device(), &bci, nullptr, &b);
    if (r == VK_SUCCESS && b) vkDestroyBuffer(ctx.device(), b, nullptr);
    EXPECT_GT(ctx.validation_message_count(), 0u);
    EXPECT_THROW(ctx.throw_if_validation_failed(), Error);
    EXPECT_EQ(ctx.validation_message_count(), 0u);
}

TEST(Runtime, UnknownDeviceIsClearError) {
    DeviceOptions opt;
    opt.selector = "no-such-gpu-xyz";
    try {
        vk::VulkanContext ctx(opt);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("no device name contains 'no-such-gpu-xyz'"), std::string::npos);
    }
    opt.selector = "99";
    EXPECT_THROW(vk::VulkanContext ctx(opt), Error);
}

TEST(Runtime, VkResultErrorNamesCallAndResult) {
    try {
        OFFNET_VK(VK_ERROR_DEVICE_LOST);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("VK_ERROR_DEVICE_LOST"), std::string::npos);
    }
}

TEST(Runtime, BarriersFollowBufferAccesses) {
    auto& g = test::test_gpu();
    Tensor a = random_tensor({1000}, 1), b = random_tensor({1000}, 2);
    auto ga = gpu::upload(g, a, "a"), gb = gpu::upload(g, b, "b");
    auto t = gpu::empty(g, {1000}, "t"), u = gpu::empty(g, {1000}, "u"), v = gpu::empty(g, {1000}, "v");
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    gpu::elementwise(seq, gpu::Elementwise::Add, ga, &gb, t);  // writes t
    gpu::elementwise(seq, gpu::Elementwise::Mul, ga, &gb, u);  // independent: no barrier
    EXPECT_EQ(seq.barrier_count(), 0u);
    gpu::elementwise(seq, gpu::Elementwise::Add, t, &u, v);  // reads t, u: barrier
    EXPECT_EQ(seq.barrier_count(), 1u);
    gpu::elementwise(seq, gpu::Elementwise::Relu, ga, nullptr, t);  // writes t after a read: barrier
    EXPECT_EQ(seq.barrier_count(), 2u);
    seq.end();
    seq.submit_and_wait();
    Tensor got = gpu::download(v);
    for (int i = 0; i < 1000; ++i) ASSERT_FLOAT_EQ(got.data[i], (a.data[i] + b.data[i]) + (a.data[i] * b.data[i]));
    // The sequence replays: a second submission gives the same result.
    seq.submit_and_wait();
    EXPECT_EQ(gpu::download(v).data, got.data);
}

TEST(Runtime, SubmitThenWaitLetsTheHostWorkMeanwhile) {
    auto& g = test::test_gpu();
    Tensor a = random_tensor({4096}, 3), b = random_tensor({4096}, 4);
    auto ga = gpu::upload(g, a, "a"), gb = gpu::upload(g, b, "b"), y = gpu::empty(g, {4096}, "y");
    vk::CommandSequence seq(g.ctx, g.pipelines);
    EXPECT_THROW(seq.wait(), Error) << "nothing submitted yet";
    seq.begin();
    gpu::elementwise(seq, gpu::Elementwise::Mul, ga, &gb, y);
    seq.mark("mul");
    seq.end();
    seq.submit();
    EXPECT_TRUE(seq.in_flight());
    EXPECT_THROW(seq.stage_times_ms(), Error) << "timestamps are not ready while in flight";
    seq.submit();  // re-submitting waits for the first submission first
    seq.wait();
    EXPECT_FALSE(seq.in_flight());
    const Tensor got = gpu::download(y);
    for (int i = 0; i < 4096; ++i) ASSERT_EQ(got.data[i], a.data[i] * b.data[i]);
    {
        vk::CommandSequence in_flight(g.ctx, g.pipelines);
        in_flight.begin();
        gpu::elementwise(in_flight, gpu::Elementwise::Add, ga, &gb, y);
        in_flight.end();
        in_flight.submit();
    }  // destroyed while in flight: the destructor waits, so freeing it is no validation error
    EXPECT_EQ(g.ctx.validation_message_count(), 0u);
    EXPECT_EQ(gpu::download(y).data[7], a.data[7] + b.data[7]);
}

// A recorded sequence holds every buffer its commands use: the tensors' owners may drop them in
// any order (a network's members go before a base class's sequence) without freeing memory
// under work in flight, which crashed SwiftShader after a fence timeout. The sequence lets them
// go when it is recorded again or destroyed, after its work.
TEST(Runtime, ARecordedSequenceKeepsItsBuffersAlive) {
    auto& g = test::test_gpu();
    const Tensor a = random_tensor({4096}, 5), b = random_tensor({4096}, 6);
    std::weak_ptr<vk::Buffer> a_buffer, y_buffer;
    Tensor got;
    {
        vk::CommandSequence seq(g.ctx, g.pipelines);
        {
            auto ga = gpu::upload(g, a, "a"), gb = gpu::upload(g, b, "b"), y = gpu::empty(g, {4096}, "y");
            a_buffer = ga.buffer;
            y_buffer = y.buffer;
            seq.begin();
            gpu::elementwise(seq, gpu::Elementwise::Add, ga, &gb, y);
            seq.end();
            seq.submit();
        }  // every tensor dropped while the work is in flight
        EXPECT_FALSE(a_buffer.expired()) << "the sequence holds what its commands read";
        ASSERT_FALSE(y_buffer.expired()) << "and what they write";
        seq.wait();
        const std::shared_ptr<vk::Buffer> y = y_buffer.lock();
        got = gpu::download(gpu::GpuTensor{y, {4096}});
        seq.submit();  // replays need them as much
        seq.wait();
        seq.begin();  // a new recording lets the old buffers go
        EXPECT_TRUE(a_buffer.expired());
        EXPECT_FALSE(y_buffer.expired()) << "still held here by `y`";
        seq.end();
    }
    EXPECT_TRUE(y_buffer.expired());
    for (int i = 0; i < 4096; ++i) ASSERT_EQ(got.data[i], a.data[i] + b.data[i]);
    EXPECT_EQ(g.ctx.validation_message_count(), 0u);
}

TEST(Runtime, KeepFreedMemoryForReuseTakesEffectOnGlibc) {
#if defined(__SANITIZE_ADDRESS__)
    GTEST_SKIP() << "AddressSanitizer's allocator replaces malloc; its mallopt always returns 0";
#elif defined(__GLIBC__)
    // mallopt must have accepted both settings (an #if on __GLIBC__ before any libc header
    // once made this a silent no-op).
    EXPECT_TRUE(keep_freed_memory_for_reuse());
#else
    GTEST_SKIP() << "not glibc";
#endif
}

TEST(Runtime, ElementwiseChunksPastTheBindingLimit) {
    auto& g = test::test_gpu();
    const uint64_t limit = g.ctx.properties().limits.maxStorageBufferRange;
    if (limit > (256ull << 20)) GTEST_SKIP() << "device binding limit is large; chunking not exercised";
    const int64_t n = static_cast<int64_t>(limit / 4 + 4099);  // more floats than one binding holds
    Tensor a(std::vector<int64_t>{n}), b(std::vector<int64_t>{n});
    for (int64_t i = 0; i < n; ++i) {
        a.data[i] = float(i % 1000);
        b.data[i] = float(i % 7);
    }
    auto ga = gpu::upload(g, a, "big_a"), gb = gpu::upload(g, b, "big_b");
    auto y = gpu::empty(g, {n}, "big_y");
    gpu::run_now(g, [&](vk::CommandSequence& s) { gpu::elementwise(s, gpu::Elementwise::Add, ga, &gb, y); });
    Tensor got = gpu::download(y);
    for (int64_t i : {int64_t(0), n / 2, n - 4099, n - 1}) EXPECT_EQ(got.data[i], a.data[i] + b.data[i]) << i;
    int64_t bad = 0;
    int64_t first_bad = -1;
    for (int64_t i = 0; i < n; ++i)
        if (got.data[i] != a.data[i] + b.data[i] && bad++ == 0) first_bad = i;
    EXPECT_EQ(first_bad, -1) << "got " << (first_bad >= 0 ? got.data[first_bad] : 0.f);
    EXPECT_EQ(bad, 0);
}

TEST(Runtime, OversizedBindingIsRejected) {
    auto& g = test::test_gpu();
    const uint64_t limit = g.ctx.properties().limits.maxStorageBufferRange;
    if (limit > (256ull << 20)) GTEST_SKIP();
    auto x = gpu::empty(g, {static_cast<int64_t>(limit / 4 / 64 + 1), 64}, "too_big");
    auto gamma = gpu::empty(g, {64}, "g");
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    try {
        gpu::layernorm(seq, x, gamma, gamma, 1e-5f, x);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("maxStorageBufferRange"), std::string::npos) << e.what();
    }
    seq.end();
}

TEST(Tensor, NpyRoundTripAndErrors) {
    Tensor t = random_tensor({2, 3, 5}, 7);
    std::string path = std::string(OFFNET_BINARY_DIR) + "/rt.npy";
    save_npy(path, t);
    Tensor u = load_npy(path);
    EXPECT_EQ(u.shape, t.shape);
    EXPECT_EQ(u.data, t.data);
    EXPECT_THROW(load_npy(path + ".missing"), Error);
    FILE* f = std::fopen(path.c_str(), "r+b");
    std::fseek(f, 0, SEEK_END);
    long size = std::ftell(f);
    std::fclose(f);
    ASSERT_EQ(truncate(path.c_str(), size - 8), 0);
    try {
        load_npy(path);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
    }
}

namespace {
// Sets (or with nullptr unsets) environment variables for one scope, restoring them after.
class ScopedEnv {
public:
    void set(const char* name, const char* value) {
        if (!saved_.count(name)) {
            const char* old = std::getenv(name);
            saved_[name] = old ? std::optional<std::string>(old) : std::nullopt;
        }
        if (value)
            setenv(name, value, 1);
        else
            unsetenv(name);
    }
    ~ScopedEnv() {
        for (const auto& [name, value] : saved_) {
            if (value)
                setenv(name.c_str(), value->c_str(), 1);
            else
                unsetenv(name.c_str());
        }
    }

private:
    std::map<std::string, std::optional<std::string>> saved_;
};
std::string env_value(const char* name) {
    const char* v = std::getenv(name);
    return v ? v : "";
}
}  // namespace

// Mesa 22.3 keys its llvmpipe disk cache without the vector width (lavapipe_shader_cache.hpp):
// each width must get a folder of its own, a child at another width must move to its width's
// folder (not nest one inside the other), and nothing changes where the cache is off.
TEST(Runtime, ShaderCacheFolderPerLavapipeVectorWidth) {
    const std::filesystem::path root = std::filesystem::temp_directory_path() / "offnet-shader-cache-test";
    std::filesystem::remove_all(root);
    ScopedEnv env;
    env.set("MESA_SHADER_CACHE_DISABLE", nullptr);
    env.set("MESA_SHADER_CACHE_DIR", root.c_str());
    env.set("LP_NATIVE_VECTOR_WIDTH", "128");
    const std::string at128 = separate_lavapipe_shader_cache_by_width();
    EXPECT_EQ(at128, (root / "offnet-lp-width-128").string());
    EXPECT_EQ(env_value("MESA_SHADER_CACHE_DIR"), at128);
    EXPECT_TRUE(std::filesystem::is_directory(at128));
    env.set("LP_NATIVE_VECTOR_WIDTH", "512");  // a child started at another width
    const std::string at512 = separate_lavapipe_shader_cache_by_width();
    EXPECT_EQ(at512, (root / "offnet-lp-width-512").string());
    EXPECT_NE(at512, at128);

    env.set("MESA_SHADER_CACHE_DIR", nullptr);  // Mesa's fallbacks: XDG_CACHE_HOME, then HOME/.cache
    env.set("XDG_CACHE_HOME", (root / "xdg").c_str());
    EXPECT_EQ(separate_lavapipe_shader_cache_by_width(), (root / "xdg" / "offnet-lp-width-512").string());
    env.set("MESA_SHADER_CACHE_DIR", nullptr);
    env.set("XDG_CACHE_HOME", nullptr);
    env.set("HOME", (root / "home").c_str());
    EXPECT_EQ(separate_lavapipe_shader_cache_by_width(), (root / "home" / ".cache" / "offnet-lp-width-512").string());

    env.set("MESA_SHADER_CACHE_DIR", root.c_str());
    env.set("MESA_SHADER_CACHE_DISABLE", "true");  // no cache: nothing to separate
    EXPECT_EQ(separate_lavapipe_shader_cache_by_width(), "");
    EXPECT_EQ(env_value("MESA_SHADER_CACHE_DIR"), root.string());
    env.set("MESA_SHADER_CACHE_DISABLE", nullptr);
    env.set("LP_NATIVE_VECTOR_WIDTH", nullptr);  // lavapipe's own default width: Mesa's default folder
    EXPECT_EQ(separate_lavapipe_shader_cache_by_width(), "");
    env.set("LP_NATIVE_VECTOR_WIDTH", "wide");
    EXPECT_EQ(separate_lavapipe_shader_cache_by_width(), "");
    std::filesystem::remove_all(root);
}

// How long a submission may run before it is called hung: DeviceOptions::fence_timeout_s, else
// OFFNET_FENCE_TIMEOUT_S, else 10 minutes (a slow software device needs longer: SwiftShader runs
// OFF-Net b2 at 1280x704 in ~8 minutes a frame). A bad value is an error naming where it came from.
TEST(Runtime, FenceTimeoutComesFromOptionsThenEnvironment) {
    ScopedEnv env;
    env.set("OFFNET_FENCE_TIMEOUT_S", nullptr);
    DeviceOptions o;
    o.validation = true;
    EXPECT_EQ(vk::VulkanContext(o).fence_timeout_ns(), 600ull * 1000 * 1000 * 1000);
    env.set("OFFNET_FENCE_TIMEOUT_S", "3600");
    EXPECT_EQ(vk::VulkanContext(o).fence_timeout_ns(), 3600ull * 1000 * 1000 * 1000);
    o.fence_timeout_s = 2.5;  // the option wins over the environment
    EXPECT_EQ(vk::VulkanContext(o).fence_timeout_ns(), 2500ull * 1000 * 1000);
    const auto expect_refused = [&](const char* from) {
        try {
            vk::VulkanContext bad(o);
            ADD_FAILURE() << "a bad fence timeout was accepted (" << from << ")";
        } catch (const InvalidArgument& e) {
            EXPECT_NE(std::string(e.what()).find(from), std::string::npos) << e.what();
        }
    };
    o.fence_timeout_s = -1;
    expect_refused("DeviceOptions::fence_timeout_s");
    o.fence_timeout_s = 0;
    for (const char* bad : {"ten", "0", "-5", "1e9", "60s"}) {
        SCOPED_TRACE(bad);
        env.set("OFFNET_FENCE_TIMEOUT_S", bad);
        expect_refused("OFFNET_FENCE_TIMEOUT_S");
    }
}
