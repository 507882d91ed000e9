// Faults of the Vulkan runtime, injected with vk::FaultInjection (host/vk/fault_injection.hpp)
// and seen through the public API (Engine, load_device_model, FramePipeline): the n-th memory
// allocation fails with VK_ERROR_OUT_OF_DEVICE_MEMORY, the n-th fence wait returns
// VK_ERROR_DEVICE_LOST or VK_TIMEOUT. Each must be a clear error that frees everything (live
// VkDeviceMemory / VkBuffer counts back to what they were, and no leaked object reported by the
// validation layers at vkDestroyDevice), and then: after an allocation failure or a timeout the
// same engine's next frame gives the fault-free result, bit for bit; after a device loss the
// engine refuses all further work with DeviceLost, and a new engine works.
//
// A frame here is the synthetic LiDAR scene below through FramePipeline (128x64 sensor) and
// OFF-Net b1 with random weights at 64x32: small, so that every allocation of a frame and a
// sample of the model upload's can each be failed once within a minute on lavapipe.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "host/gpu_tensor.hpp"
#include "host/vk/context.hpp"
#include "host/vk/fault_injection.hpp"
#include "model/net/engine_gpu.hpp"
#include "offnet/error.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"
#include "offnet/network.hpp"

using namespace offnet;

namespace {

constexpr int kNetW = 64, kNetH = 32;

std::unique_ptr<Engine> new_engine() {
    DeviceOptions opt;
    opt.validation = true;
    if (const char* d = std::getenv("OFFNET_TEST_DEVICE")) opt.selector = d;
    return std::make_unique<Engine>(opt);
}

vk::FaultInjection& faults(Engine& e) { return engine_gpu(e).ctx.faults(); }

// A pinhole camera over a ground plane 1.5 m below it, seen by a "LiDAR" in camera coordinates
// (x right, y down, z forward): M = K [I | 0], keep z >= 0.
struct Scene {
    FrameConfig config;
    PointCloud scan, big_scan;  // big_scan has more points than the first frame's buffer holds
    ImageU8 rgb;
};

PointCloud ground_points(int columns, int rows) {
    PointCloud pc;
    for (int r = 0; r < rows; ++r)
        for (int c = 0; c < columns; ++c) {
            const float z = 2.0f + 28.0f * r / rows, x = (c - columns / 2) * z / columns;
            pc.xyz.insert(pc.xyz.end(), {x, 1.5f + 0.01f * (c % 3), z});
        }
    return pc;
}

Scene make_scene() {
    Scene s;
    FrameConfig& c = s.config;
    c.width = 128, c.height = 64;
    c.intrinsics = {60.0f, 60.0f, 64.0f, 32.0f};
    c.shift_cy_by_8 = false;
    c.projection = ProjectionParams{{60, 0, 64, 0, 0, 60, 32, 0, 0, 0, 1, 0}, {0, 0, 1, 0}, c.width, c.height};
    c.net_width = kNetW, c.net_height = kNetH;
    s.scan = ground_points(40, 30);
    s.big_scan = ground_points(80, 60);
    s.rgb.width = 96, s.rgb.height = 48, s.rgb.channels = 3;
    s.rgb.data.resize(size_t(96) * 48 * 3);
    for (size_t i = 0; i < s.rgb.data.size(); ++i) s.rgb.data[i] = static_cast<uint8_t>((i * 37) % 251);
    return s;
}

const Scene& scene() {
    static const Scene s = make_scene();
    return s;
}
const StateDict& weights() {
    static const StateDict st = random_state_dict(net_config_for_variant("b1"), 11);
    return st;
}

// One frame: sensor pipeline, then the network on its outputs.
Tensor run_frame(FramePipeline& pipe, DeviceModel& model, const PointCloud& scan) {
    FrameInputs in;
    in.lidar = &scan;
    in.rgb = &scene().rgb;
    const FrameResults r = pipe.run(in, false);
    return model.forward(r.rgb, r.sn);
}

// What a fault-free engine gives for the scene (the reference every recovery must reproduce).
struct Reference {
    Tensor logits, big_logits;
    int64_t upload_allocations = 0;    // vkAllocateMemory calls of load_device_model
    int64_t pipeline_allocations = 0;  // of the FramePipeline and its first frame
    int64_t frame_fence_waits = 3;     // "project", "frame", the network
};

const Reference& reference() {
    static const Reference ref = [] {
        Reference r;
        auto engine = new_engine();
        vk::FaultInjection& f = faults(*engine);
        auto model = load_device_model(*engine, weights(), kNetW, kNetH);
        r.upload_allocations = f.live_memory_allocations();
        FramePipeline pipe(*engine, scene().config);
        r.logits = run_frame(pipe, *model, scene().scan);
        r.pipeline_allocations = f.live_memory_allocations() - r.upload_allocations;
        r.big_logits = run_frame(pipe, *model, scene().big_scan);
        return r;
    }();
    return ref;
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// The live-object counts of an engine, to compare before and after an error.
struct Live {
    int64_t memory, buffers;
    bool operator==(const Live& o) const { return memory == o.memory && buffers == o.buffers; }
};
Live live(Engine& e) { return {faults(e).live_memory_allocations(), faults(e).live_buffers()}; }
std::ostream& operator<<(std::ostream& os, const Live& l) {
    return os << l.memory << " VkDeviceMemory, " << l.buffers << " VkBuffer";
}

// Destroys the engine and returns what the validation layers reported at its vkDestroyDevice.
std::vector<std::string> destroy(std::unique_ptr<Engine>& engine) {
    vk::VulkanContext::take_teardown_validation_messages();  // only this engine's
    engine.reset();
    return vk::VulkanContext::take_teardown_validation_messages();
}

std::string joined(const std::vector<std::string>& msgs) {
    std::string all;
    for (const auto& m : msgs) all += "\n  " + m;
    return all;
}

// The allocation indices to fail out of `total`: first, second, a spread, the last two.
std::vector<int64_t> sample(int64_t total, int inner) {
    std::vector<int64_t> n = {1, 2};
    for (int i = 1; i <= inner; ++i) n.push_back(total * i / (inner + 1));
    n.push_back(total - 1);
    n.push_back(total);
    std::vector<int64_t> out;
    for (int64_t v : n)
        if (v >= 1 && v <= total && (out.empty() || v > out.back())) out.push_back(v);
    return out;
}

void expect_out_of_memory(const std::function<void()>& call, const std::string& what) {
    try {
        call();
        ADD_FAILURE() << what << ": no error";
    } catch (const OutOfDeviceMemory& e) {
        const std::string msg = e.what();
        EXPECT_TRUE(contains(msg, "buffer '") && contains(msg, " bytes (") && contains(msg, "out of device memory"))
            << what << ": " << msg;
    } catch (const std::exception& e) {
        ADD_FAILURE() << what << ": not an OutOfDeviceMemory error: " << e.what();
    }
}

}  // namespace

TEST(VkFaults, ValidationReportsAnObjectLeakedAtTeardown) {
    // The teardown check the tests below rely on can fail: a VkBuffer never destroyed is reported.
    auto engine = new_engine();
    ASSERT_TRUE(engine_gpu(*engine).ctx.validation_enabled());
    VkBufferCreateInfo bci{VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO};
    bci.size = 256;
    bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
    VkBuffer leaked = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreateBuffer(engine_gpu(*engine).ctx.device(), &bci, nullptr, &leaked), VK_SUCCESS);
    const std::vector<std::string> msgs = destroy(engine);
    ASSERT_FALSE(msgs.empty());
    EXPECT_TRUE(contains(joined(msgs), "VkBuffer")) << joined(msgs);
}

TEST(VkFaults, FaultsFireOnceAndOnlyWhenArmed) {
    auto engine = new_engine();
    gpu::Gpu& g = engine_gpu(*engine);
    vk::FaultInjection& f = faults(*engine);
    EXPECT_EQ(live(*engine), (Live{0, 0}));
    f.fail_allocation_at(3);
    auto a = gpu::empty(g, {16}, "a"), b = gpu::empty(g, {16}, "b");
    try {
        gpu::empty(g, {1000}, "third");
        ADD_FAILURE() << "third allocation did not fail";
    } catch (const OutOfDeviceMemory& e) {
        EXPECT_TRUE(contains(e.what(), "buffer 'third' of 4000 bytes")) << e.what();
    }
    EXPECT_EQ(f.allocation_faults_fired(), 1);
    EXPECT_EQ(live(*engine), (Live{2, 2})) << "the failed buffer's VkBuffer was not destroyed";
    auto c = gpu::empty(g, {16}, "fourth");  // fired once: disarmed again
    EXPECT_EQ(live(*engine), (Live{3, 3}));
    EXPECT_THROW(f.fail_allocation_at(-1), Error);
    EXPECT_THROW(f.fail_fence_wait_at(1, VK_ERROR_OUT_OF_HOST_MEMORY), Error);
    f.fail_allocation_at(1);
    f.disarm();
    auto d = gpu::empty(g, {16}, "after disarm");
    EXPECT_EQ(f.allocation_faults_fired(), 1);
    a = b = c = d = gpu::GpuTensor{};
    EXPECT_EQ(live(*engine), (Live{0, 0}));
    EXPECT_EQ(engine_gpu(*engine).ctx.validation_message_count(), 0u);
    const std::vector<std::string> leaks = destroy(engine);
    EXPECT_TRUE(leaks.empty()) << joined(leaks);
}

TEST(VkFaults, TwoThreadsAllocatingWhileArmedSeeExactlyOneFailure) {
    auto engine = new_engine();
    vk::FaultInjection& f = faults(*engine);
    constexpr int kPerThread = 40;
    f.fail_allocation_at(kPerThread);  // somewhere in the middle of the 80 allocations
    std::atomic<int> failures{0};
    auto work = [&](const char* who) {
        std::vector<gpu::GpuTensor> kept;
        for (int i = 0; i < kPerThread; ++i) {
            try {
                kept.push_back(gpu::empty(engine_gpu(*engine), {64}, std::string(who) + std::to_string(i)));
            } catch (const OutOfDeviceMemory&) {
                ++failures;
            }
        }
    };
    std::thread t1(work, "t1."), t2(work, "t2.");
    t1.join();
    t2.join();
    EXPECT_EQ(failures.load(), 1);
    EXPECT_EQ(f.allocation_faults_fired(), 1);
    EXPECT_EQ(live(*engine), (Live{0, 0}));
    const std::vector<std::string> leaks = destroy(engine);
    EXPECT_TRUE(leaks.empty()) << joined(leaks);
}

TEST(VkFaults, AllocationFailureDuringModelUploadThenTheSameEngineRunsFrames) {
    const Reference& ref = reference();
    ASSERT_GT(ref.upload_allocations, 10);
    auto engine = new_engine();
    vk::FaultInjection& f = faults(*engine);
    auto pipe = std::make_unique<FramePipeline>(*engine, scene().config);
    {
        auto model = load_device_model(*engine, weights(), kNetW, kNetH);
        run_frame(*pipe, *model, scene().scan);  // the pipeline's first frame allocates too
    }
    const Live before = live(*engine);
    const std::vector<int64_t> ns = sample(ref.upload_allocations, 3);
    for (int64_t n : ns) {
        SCOPED_TRACE("allocation " + std::to_string(n) + " of " + std::to_string(ref.upload_allocations));
        f.fail_allocation_at(n);
        const int64_t fired = f.allocation_faults_fired();
        expect_out_of_memory([&] { load_device_model(*engine, weights(), kNetW, kNetH); }, "model upload");
        EXPECT_EQ(f.allocation_faults_fired(), fired + 1);
        EXPECT_EQ(live(*engine), before) << "the failed upload left objects allocated";
        EXPECT_FALSE(engine->lost());
        auto model = load_device_model(*engine, weights(), kNetW, kNetH);
        const Tensor logits = run_frame(*pipe, *model, scene().scan);
        EXPECT_EQ(logits.data, ref.logits.data) << "the frame after the failure differs";
    }
    EXPECT_EQ(live(*engine), before);
    pipe.reset();
    EXPECT_EQ(live(*engine), (Live{0, 0}));
    EXPECT_EQ(engine_gpu(*engine).ctx.validation_message_count(), 0u);
    const std::vector<std::string> leaks = destroy(engine);
    EXPECT_TRUE(leaks.empty()) << joined(leaks);
    std::printf(
        "  failed allocations %s of the upload's %lld\n",
        [&] {
            std::string s;
            for (int64_t n : ns) s += std::to_string(n) + " ";
            return s;
        }()
            .c_str(),
        static_cast<long long>(ref.upload_allocations));
}

TEST(VkFaults, AllocationFailureDuringAFrameThenTheNextFrameWorks) {
    // Every allocation of a new FramePipeline and its first frame (its buffers, the rgb source,
    // the point and triangle buffers), then a frame whose larger scan reallocates the points.
    const Reference& ref = reference();
    ASSERT_GT(ref.pipeline_allocations, 4);
    auto engine = new_engine();
    vk::FaultInjection& f = faults(*engine);
    auto model = load_device_model(*engine, weights(), kNetW, kNetH);
    const Live before = live(*engine);
    for (int64_t n = 1; n <= ref.pipeline_allocations; ++n) {
        SCOPED_TRACE("allocation " + std::to_string(n) + " of " + std::to_string(ref.pipeline_allocations));
        f.fail_allocation_at(n);
        std::unique_ptr<FramePipeline> pipe;
        expect_out_of_memory(
            [&] {
                pipe = std::make_unique<FramePipeline>(*engine, scene().config);
                run_frame(*pipe, *model, scene().scan);
            },
            "first frame");
        EXPECT_EQ(f.allocation_faults_fired(), n);
        if (!pipe) {
            EXPECT_EQ(live(*engine), before) << "the failed pipeline left objects allocated";
            pipe = std::make_unique<FramePipeline>(*engine, scene().config);
        }
        // The next frame, on the same pipeline when it was made (its state survived the error),
        // holds what a fault-free first frame holds: nothing of the failed one is left over.
        EXPECT_EQ(run_frame(*pipe, *model, scene().scan).data, ref.logits.data);
        EXPECT_EQ(live(*engine).memory, before.memory + ref.pipeline_allocations);
        EXPECT_EQ(live(*engine).buffers, before.buffers + ref.pipeline_allocations);
        // Reallocation in a later frame: the larger scan does not fit the points buffer.
        if (n == ref.pipeline_allocations) {
            f.fail_allocation_at(1);
            expect_out_of_memory([&] { run_frame(*pipe, *model, scene().big_scan); }, "larger scan");
            EXPECT_EQ(run_frame(*pipe, *model, scene().big_scan).data, ref.big_logits.data);
            EXPECT_EQ(run_frame(*pipe, *model, scene().scan).data, ref.logits.data);
        }
        pipe.reset();
        EXPECT_EQ(live(*engine), before);
    }
    EXPECT_EQ(engine_gpu(*engine).ctx.validation_message_count(), 0u);
    model.reset();
    EXPECT_EQ(live(*engine), (Live{0, 0}));
    const std::vector<std::string> leaks = destroy(engine);
    EXPECT_TRUE(leaks.empty()) << joined(leaks);
}

TEST(VkFaults, FenceTimeoutIsAnErrorAndTheNextFrameWorks) {
    const Reference& ref = reference();
    auto engine = new_engine();
    vk::FaultInjection& f = faults(*engine);
    auto model = load_device_model(*engine, weights(), kNetW, kNetH);
    FramePipeline pipe(*engine, scene().config);
    for (int64_t n = 1; n <= ref.frame_fence_waits; ++n) {
        SCOPED_TRACE("fence wait " + std::to_string(n));
        f.fail_fence_wait_at(n, VK_TIMEOUT);
        try {
            run_frame(pipe, *model, scene().scan);
            ADD_FAILURE() << "no error";
        } catch (const DeviceLost& e) {
            ADD_FAILURE() << "a timeout is not a lost device: " << e.what();
        } catch (const Error& e) {
            EXPECT_TRUE(contains(e.what(), "did not finish within the fence timeout")) << e.what();
            EXPECT_TRUE(contains(e.what(), "OFFNET_FENCE_TIMEOUT_S")) << "names how to wait longer: " << e.what();
        }
        EXPECT_EQ(f.fence_wait_faults_fired(), n);
        EXPECT_FALSE(engine->lost());
        // The timed-out work is waited for again by the next use of its sequence.
        EXPECT_EQ(run_frame(pipe, *model, scene().scan).data, ref.logits.data);
    }
    // The waits above were all of a frame's: a fault armed one further does not fire in it.
    const int64_t fired = f.fence_wait_faults_fired();
    f.fail_fence_wait_at(ref.frame_fence_waits + 1, VK_TIMEOUT);
    EXPECT_EQ(run_frame(pipe, *model, scene().scan).data, ref.logits.data);
    EXPECT_EQ(f.fence_wait_faults_fired(), fired)
        << "a frame has more than " << ref.frame_fence_waits << " fence waits";
    f.disarm();
    EXPECT_EQ(engine_gpu(*engine).ctx.validation_message_count(), 0u);
}

TEST(VkFaults, DeviceLostAtAFenceWaitThenTheEngineRefusesWorkAndANewEngineWorks) {
    const Reference& ref = reference();
    for (int64_t n = 1; n <= ref.frame_fence_waits; ++n) {
        SCOPED_TRACE("fence wait " + std::to_string(n) + " of a frame");
        auto engine = new_engine();
        vk::FaultInjection& f = faults(*engine);
        auto model = load_device_model(*engine, weights(), kNetW, kNetH);
        auto pipe = std::make_unique<FramePipeline>(*engine, scene().config);
        f.fail_fence_wait_at(n);
        try {
            run_frame(*pipe, *model, scene().scan);
            ADD_FAILURE() << "no error";
        } catch (const DeviceLost& e) {
            EXPECT_TRUE(contains(e.what(), "was lost (VK_ERROR_DEVICE_LOST) while waiting for GPU work")) << e.what();
        }
        EXPECT_EQ(f.fence_wait_faults_fired(), 1);
        EXPECT_TRUE(engine->lost());
        // Every further use is the same clear error, not undefined behaviour.
        auto expect_lost = [&](const std::function<void()>& call, const char* what) {
            try {
                call();
                ADD_FAILURE() << what << " worked on a lost device";
            } catch (const DeviceLost& e) {
                EXPECT_TRUE(contains(e.what(), "was lost")) << what << ": " << e.what();
            } catch (const std::exception& e) {
                ADD_FAILURE() << what << ": not a DeviceLost error: " << e.what();
            }
        };
        expect_lost([&] { run_frame(*pipe, *model, scene().scan); }, "the next frame");
        const Tensor zeros({1, 3, kNetH, kNetW});
        expect_lost([&] { model->forward(zeros, zeros); }, "forward");
        expect_lost([&] { load_device_model(*engine, weights(), kNetW, kNetH); }, "a new model");
        expect_lost([&] { FramePipeline(*engine, scene().config); }, "a new pipeline");
        pipe.reset();
        model.reset();
        EXPECT_EQ(live(*engine), (Live{0, 0})) << "objects left after the loss";
        EXPECT_EQ(engine_gpu(*engine).ctx.validation_message_count(), 0u);
        const std::vector<std::string> leaks = destroy(engine);
        EXPECT_TRUE(leaks.empty()) << joined(leaks);
    }
    // A new engine works.
    auto engine = new_engine();
    auto model = load_device_model(*engine, weights(), kNetW, kNetH);
    FramePipeline pipe(*engine, scene().config);
    EXPECT_FALSE(engine->lost());
    EXPECT_EQ(run_frame(pipe, *model, scene().scan).data, ref.logits.data);
}
