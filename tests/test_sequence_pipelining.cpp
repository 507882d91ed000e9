// Sequence mode (offnet::run_sequence, model/net/frame_sequence.cpp, which infer, eval, demo and
// Python's run_many use): FreespaceRunner::prepare() of frame t+1 on a worker thread while finish()
// of frame t runs the network on this one, both submitting to the one device queue. The result
// must equal running the frames one after another, bit for bit, with the validation layers
// (thread-safety checks included) silent; a frame that cannot run is skipped in its place, and
// what is not the frame's fault ends the sequence.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "host/gpu_tensor.hpp"
#include "model/net/engine_gpu.hpp"
#include "offnet/error.hpp"
#include "offnet/freespace.hpp"
#include "offnet/net_config.hpp"
#include "offnet/network.hpp"
#include "support/compare.hpp"

using namespace offnet;

namespace {

std::vector<FrameFiles> kitti_lidar_frames() {
    const std::string dir = std::string(OFFNET_SOURCE_DIR) + "/data/kitti-object/training/";
    std::vector<FrameFiles> frames;
    for (const char* id : {"000000", "000001", "000002"}) {
        FrameFiles f;
        f.name = id;
        f.image = dir + "image_2/" + id + ".png";
        f.lidar = dir + "velodyne/" + id + ".bin";
        f.calib = dir + "calib/" + id + ".txt";
        frames.push_back(f);
    }
    return frames;
}

}  // namespace

TEST(SequencePipelining, PrepareOnAWorkerWhileTheNetworkRunsEqualsOneByOne) {
    const StateDict weights = random_state_dict(net_config_for_variant("b1"), 5);
    RunnerOptions opt;
    opt.kitti = true;
    opt.net_width = 320;
    opt.net_height = 96;
    const std::vector<FrameFiles> frames = kitti_lidar_frames();
    Engine& engine = test::test_engine();

    std::vector<Tensor> one_by_one;
    {
        FreespaceRunner runner(&engine, &weights, opt);
        for (const FrameFiles& f : frames) one_by_one.push_back(runner.run(f).logits);
    }
    FreespaceRunner runner(&engine, &weights, opt);
    size_t ran = 0;
    SequenceCallbacks c;
    c.load = [&](size_t i) { return runner.load(frames[i]); };
    c.done = [&](size_t i, FrameOutput& out) {
        ASSERT_EQ(i, ran++) << "frames out of order";
        ASSERT_EQ(out.logits.shape, one_by_one[i].shape) << frames[i].name;
        EXPECT_EQ(out.logits.data, one_by_one[i].data) << frames[i].name << ": pipelined logits differ";
        // The LiDAR path ran: a triangulation stage was timed.
        bool triangulated = false;
        for (const StageTime& t : out.times) triangulated |= t.stage == "triangulate (host)";
        EXPECT_TRUE(triangulated) << frames[i].name;
    };
    c.skipped = [&](size_t i, const std::string& why) { ADD_FAILURE() << frames[i].name << " skipped: " << why; };
    run_sequence(runner, frames.size(), c);
    EXPECT_EQ(ran, frames.size());
    EXPECT_EQ(engine_gpu(engine).ctx.validation_message_count(), 0u);
}

namespace {

// The geometric baseline on the CPU reference: a runner without a device or weights, so that the
// sequence's bookkeeping is tested in seconds.
RunnerOptions geometric_kitti() {
    RunnerOptions opt;
    opt.geometric = true;
    opt.kitti = true;
    opt.net_width = 320;
    opt.net_height = 96;
    return opt;
}

}  // namespace

TEST(RunSequence, SkipsWhatCannotRunInItsPlaceAndRunsTheRest) {
    FreespaceRunner runner(nullptr, nullptr, geometric_kitti());
    std::vector<FrameFiles> frames = kitti_lidar_frames();
    frames.insert(frames.begin() + 1, frames[0]);
    frames[1].name = "unavailable";
    frames.insert(frames.begin() + 2, frames[0]);
    frames[2].name = "unreadable";
    frames[2].lidar += ".absent";
    std::vector<std::string> events;
    SequenceCallbacks c;
    c.unavailable = [&](size_t i) { return frames[i].name == "unavailable" ? std::string("no scan") : std::string(); };
    c.load = [&](size_t i) { return runner.load(frames[i]); };
    c.done = [&](size_t i, FrameOutput& out) {
        EXPECT_GT(out.prediction.class_map.size(), 0u);
        if (frames[i].name == "000001") throw Error("scoring failed");  // an Error from `done` skips the frame
        events.push_back("done " + frames[i].name);
    };
    c.skipped = [&](size_t i, const std::string& why) { events.push_back("skipped " + frames[i].name + ": " + why); };
    run_sequence(runner, frames.size(), c);
    ASSERT_EQ(events.size(), 5u);
    EXPECT_EQ(events[0], "done 000000");
    EXPECT_EQ(events[1], "skipped unavailable: no scan");
    EXPECT_NE(events[2].find("skipped unreadable: "), std::string::npos) << events[2];
    EXPECT_NE(events[2].find(".absent"), std::string::npos) << events[2] << ": the reason names the file";
    EXPECT_EQ(events[3], "skipped 000001: scoring failed");
    EXPECT_EQ(events[4], "done 000002");
}

TEST(RunSequence, AFullDiskOrAThrowingSkipEndsIt) {
    FreespaceRunner runner(nullptr, nullptr, geometric_kitti());
    const std::vector<FrameFiles> frames = kitti_lidar_frames();
    size_t loads = 0, done = 0;
    SequenceCallbacks c;
    c.load = [&](size_t i) {
        ++loads;
        return runner.load(frames[i]);
    };
    c.done = [&](size_t, FrameOutput&) {
        ++done;
        throw WriteError("out/000000_mask.png: no space left on device");
    };
    c.skipped = [&](size_t, const std::string& why) { ADD_FAILURE() << "skipped: " << why; };
    EXPECT_THROW(run_sequence(runner, frames.size(), c), WriteError);
    EXPECT_EQ(done, 1u);
    EXPECT_LE(loads, 2u) << "only the next frame is read ahead";

    // A skip that throws (demo: any failed frame is an error) ends it with that error.
    c.unavailable = [](size_t) { return std::string("missing image"); };
    c.skipped = [](size_t, const std::string& why) { throw InvalidArgument("frame: " + why); };
    EXPECT_THROW(run_sequence(runner, frames.size(), c), InvalidArgument);
    // stop_at_first_error: a frame's error ends it with its type kept (Python's run_many raises it).
    SequenceCallbacks strict;
    strict.stop_at_first_error = true;
    strict.load = [](size_t) -> LoadedFrame { throw InvalidArgument("frames[0]: depth has NaN"); };
    strict.done = [](size_t, FrameOutput&) {};
    strict.skipped = [](size_t, const std::string& why) { ADD_FAILURE() << "skipped: " << why; };
    EXPECT_THROW(run_sequence(runner, frames.size(), strict), InvalidArgument);
    // Without the callbacks it needs, it says so.
    EXPECT_THROW(run_sequence(runner, frames.size(), SequenceCallbacks{}), Error);
}
