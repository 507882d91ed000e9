#include "support/network_parity.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "offnet/network.hpp"

namespace offnet::test {

double argmax_agreement(const Tensor& a, const Tensor& b) {
    const int64_t plane = a.numel() / 2;
    int64_t same = 0;
    for (int64_t i = 0; i < plane; ++i) {
        bool ca = a.data[plane + i] > a.data[i], cb = b.data[plane + i] > b.data[i];
        same += ca == cb;
    }
    return plane ? double(same) / double(plane) : 1.0;
}

void check_network_against_torch(const std::string& dir, bool cpu, bool gpu_path, const Tolerance& tol,
                                 double min_agreement, const GpuNetworkOptions& gpu_options) {
    StateDict state = load_checkpoint(dir + "/weights.pth");
    Tensor rgb = load_npy(dir + "/rgb.npy"), sn = load_npy(dir + "/sn.npy"), want = load_npy(dir + "/logits.npy");
    auto check = [&](const char* who, const Tensor& got, const NetFeatures& feats) {
        SCOPED_TRACE(who);
        EXPECT_EQ(got.shape, want.shape);
        Comparison c = compare(got, want, tol);
        double agree = argmax_agreement(got, want);
        std::printf("[parity] %s %s logits: %s argmax agreement %.6f\n", who, dir.c_str(), c.summary().c_str(), agree);
        EXPECT_TRUE(c.passed(tol)) << c.summary();
        EXPECT_GE(agree, min_agreement);
        int checked = 0;
        for (const auto& [name, t] : feats) {
            std::string path = dir + "/" + name + ".npy";
            if (!std::filesystem::exists(path)) continue;
            Comparison fc = compare(t, load_npy(path), tol);
            std::printf("[parity] %s feature %s: %s\n", who, name.c_str(), fc.summary().c_str());
            EXPECT_TRUE(fc.passed(tol)) << name << ": " << fc.summary();
            ++checked;
        }
        // net_golden() writes the stages by default: a renamed map (on either side) must not turn
        // the stage checks into none.
        if (!feats.empty()) {
            EXPECT_GT(checked, 0) << "no intermediate map compared";
        }
    };
    if (cpu) {
        CpuNetwork net(state);
        NetFeatures feats;
        Tensor got = net.forward(rgb, sn, &feats);
        check("cpu", got, feats);
    }
    if (gpu_path) {
        Engine& engine = test_engine();
        GpuNetwork net(engine, state, static_cast<int>(rgb.shape[3]), static_cast<int>(rgb.shape[2]), gpu_options);
        NetFeatures feats;
        Tensor got = net.forward(rgb, sn, &feats);
        check(gpu_options.fp16_storage ? "gpu fp16-storage" : "gpu", got, feats);
        std::printf("[parity] gpu device bytes %.1f MiB\n", net.device_bytes() / 1048576.0);
        EXPECT_LT(net.device_bytes(), 2ull << 30);
    }
}

}  // namespace offnet::test
