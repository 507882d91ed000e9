#include "support/model_parity.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

namespace offnet::test {

double class_agreement_where_decided(const Tensor& got, const Tensor& want, double min_margin, int64_t* counted) {
    const int64_t plane = want.numel() / 2;
    int64_t n = 0, same = 0;
    for (int64_t i = 0; i < plane; ++i) {
        if (std::fabs(double(want.data[plane + i]) - want.data[i]) <= min_margin) continue;
        ++n;
        same += (got.data[plane + i] > got.data[i]) == (want.data[plane + i] > want.data[i]);
    }
    if (counted) *counted = n;
    return n ? double(same) / double(n) : 1.0;
}

void check_model_against_torch(const std::string& weights, const std::string& dir, bool cpu, bool gpu,
                               const ModelParityBar& bar, const GpuNetworkOptions& gpu_options) {
    const StateDict state = load_checkpoint(weights);
    const Tensor rgb = load_npy(dir + "/rgb.npy"), another = load_npy(dir + "/another.npy");
    const Tensor want = load_npy(dir + "/logits.npy");
    auto check = [&](const char* who, const Tensor& got, const ModelFeatures& feats) {
        SCOPED_TRACE(who);
        ASSERT_EQ(got.shape, want.shape);
        const Comparison c = compare(got, want, bar.logits);
        int64_t decided = 0;
        const double agree = class_agreement_where_decided(got, want, bar.min_margin, &decided);
        std::printf("[parity] %s %s logits: %s; class agreement %.6f over %lld pixels with margin > %g\n", who,
                    dir.c_str(), c.summary().c_str(), agree, static_cast<long long>(decided), bar.min_margin);
        if (bar.max_violation_fraction > 0) {
            EXPECT_LE(c.nmse, bar.logits.nmse) << c.summary();
            EXPECT_LE(double(c.violations), bar.max_violation_fraction * double(c.count)) << c.summary();
        } else {
            EXPECT_TRUE(c.passed(bar.logits)) << c.summary();
        }
        EXPECT_GE(agree, bar.min_agreement);
        EXPECT_GT(decided, want.numel() / 4) << "golden too undecided to test the classes";
        int checked = 0;
        for (const auto& [name, t] : feats) {
            const std::string path = dir + "/" + name + ".npy";
            if (!std::filesystem::exists(path)) continue;
            const Comparison fc = compare(t, load_npy(path), bar.features);
            std::printf("[parity] %s feature %s: %s\n", who, name.c_str(), fc.summary().c_str());
            EXPECT_TRUE(fc.passed(bar.features)) << name << ": " << fc.summary();
            ++checked;
        }
        if (bar.features_expected && !feats.empty()) {  // (FuseNet's device model returns no maps)
            EXPECT_GT(checked, 0) << "no intermediate map compared";
        }
    };
    if (cpu) {
        std::unique_ptr<Model> m = load_cpu_model(state);
        ModelFeatures feats;
        const Tensor got = m->forward(rgb, another, &feats);
        check("cpu", got, feats);
    }
    if (gpu) {
        std::unique_ptr<DeviceModel> m = load_device_model(test_engine(), state, static_cast<int>(rgb.shape[3]),
                                                           static_cast<int>(rgb.shape[2]), gpu_options);
        std::printf("[parity] device memory %.1f MiB (weights + activations)\n", m->device_bytes() / 1048576.0);
        if (bar.max_device_bytes) {
            EXPECT_LE(m->device_bytes(), bar.max_device_bytes);
        }
        ModelFeatures feats;
        const Tensor got = m->forward(rgb, another, bar.features_expected ? &feats : nullptr);
        check(gpu_options.fp16_storage ? "device-fp16" : "device", got, feats);
    }
}

}  // namespace offnet::test
