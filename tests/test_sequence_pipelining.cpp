// Sequence pipelining (apps/frames.cpp for_each_frame): FreespaceRunner::prepare() of frame t+1
// on a worker thread while finish() of frame t runs the network on this one, both submitting to
// the one device queue. The result must equal running the frames one after another, bit for
// bit, with the validation layers (thread-safety checks included) silent.
#include <gtest/gtest.h>

#include <future>

#include "host/gpu_tensor.hpp"
#include "model/net/engine_gpu.hpp"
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
    std::future<PreparedFrame> next =
        std::async(std::launch::async, [&] { return runner.prepare(runner.load(frames[0])); });
    for (size_t i = 0; i < frames.size(); ++i) {
        PreparedFrame frame = next.get();
        if (i + 1 < frames.size())
            next = std::async(std::launch::async, [&, i] { return runner.prepare(runner.load(frames[i + 1])); });
        const FrameOutput out = runner.finish(std::move(frame));
        ASSERT_EQ(out.logits.shape, one_by_one[i].shape) << frames[i].name;
        EXPECT_EQ(out.logits.data, one_by_one[i].data) << frames[i].name << ": pipelined logits differ";
        // The LiDAR path ran: a triangulation stage was timed.
        bool triangulated = false;
        for (const StageTime& t : out.times) triangulated |= t.stage == "triangulate (host)";
        EXPECT_TRUE(triangulated) << frames[i].name;
    }
    EXPECT_EQ(engine_gpu(engine).ctx.validation_message_count(), 0u);
}
