// OFF-Net forward pass (spec section 2), on the CPU reference and on a Vulkan device: the
// OFF-Net implementations of offnet::Model and offnet::DeviceModel (offnet/model.hpp).
//   inputs:  rgb, sn: 1 x 3 x H x W float32 (H, W multiples of 32)
//   output:  logits 1 x 2 x H/4 x W/4 float32 (class 1 = traversable)
#pragma once
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/device.hpp"
#include "offnet/export.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// Intermediate maps, in PyTorch layout (1 x C x h x w), for debugging and per-stage parity.
using NetFeatures = ModelFeatures;

// A seeded random checkpoint with every published entry (see model/offnet/random_weights.cpp).
StateDict random_state_dict(const NetConfig& config, uint32_t seed);

// Throws an Error naming the problem when H or W is not a positive multiple of 32 or the input
// shapes are not 1 x 3 x H x W and 1 x `second_channels` x H x W (3 normals; 1 for the depth
// stream of the b2-depth variant).
void check_network_inputs(const Tensor& rgb, const Tensor& sn, int second_channels = 3);

class CpuNetwork : public Model {
public:
    explicit CpuNetwork(const StateDict& state);  // validates entries and shapes
    const NetConfig& config() const { return config_; }
    const ModelInfo& info() const override { return info_; }
    Tensor forward(const Tensor& rgb, const Tensor& sn, NetFeatures* features = nullptr) const override;

private:
    const Tensor& w(const std::string& name) const;
    StateDict state_;
    NetConfig config_;
    ModelInfo info_;
};

// The ModelInfo of an OFF-Net config (parameters counted from the state when given).
ModelInfo offnet_model_info(const NetConfig& config, const StateDict* state = nullptr);

class GpuNetwork : public DeviceModel {
public:
    // Uploads the weights (decoder linears folded into the fusion conv, BatchNorm folded) and
    // records the whole forward pass for width x height once; forward() replays it.
    GpuNetwork(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options);
    GpuNetwork(Engine& engine, const StateDict& state, int width, int height, bool profile = false);
    ~GpuNetwork() override;
    GpuNetwork(const GpuNetwork&) = delete;
    GpuNetwork& operator=(const GpuNetwork&) = delete;

    const NetConfig& config() const;
    const ModelInfo& info() const override;
    int width() const override;
    int height() const override;
    bool fp16_storage() const override;
    Tensor forward(const Tensor& rgb, const Tensor& sn, NetFeatures* features = nullptr) override;
    // GPU timestamps of the last forward(), one entry per recorded stage.
    std::vector<StageTime> stage_times() const override;
    uint64_t device_bytes() const override;  // weights + activations held on the device
    // Floating-point operations (2 per multiply-add) per op label of the recording (the labels of
    // stage_times() with profile on; "decoder" for the decoder): for achieved GFLOP/s.
    std::map<std::string, double> op_flops() const override;
    // Bytes each op must move at least (every tensor it reads, weights included, once, and every
    // tensor it writes, once), per label like op_flops(): for achieved GB/s.
    std::map<std::string, double> op_bytes() const override;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace offnet
OFFNET_PUBLIC_END
