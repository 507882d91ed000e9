// What every recorded device model shares (SNE-RoadSeg, FuseNet): the one command sequence its
// forward pass replays, and the accounting `offnet bench` reads (device bytes, FLOPs and bytes per
// profile label).
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "host/vk/command_sequence.hpp"
#include "offnet/model.hpp"

namespace offnet::blocks {

class RecordedDeviceModel : public DeviceModel {
public:
    std::vector<StageTime> stage_times() const override {
        std::vector<StageTime> out;
        for (auto& [label, ms] : seq_->stage_times_ms()) out.push_back({label, ms});
        return out;
    }
    std::vector<std::pair<std::string, std::string>> stage_variants() const override { return seq_->stage_variants(); }
    uint64_t device_bytes() const override { return bytes_; }
    std::map<std::string, double> op_flops() const override { return flops_; }
    std::map<std::string, double> op_bytes() const override { return traffic_; }
    std::map<std::string, double> op_executed_flops() const override { return executed_; }

protected:
    std::unique_ptr<vk::CommandSequence> seq_;
    uint64_t bytes_ = 0;                             // weights + activations held on the device
    std::map<std::string, double> flops_, traffic_;  // per label of stage_times()
    std::map<std::string, double> executed_;         // op_executed_flops(), per label
};

}  // namespace offnet::blocks
