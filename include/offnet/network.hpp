// OFF-Net forward pass (spec section 2), on the CPU reference and on a Vulkan device.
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
#include "offnet/net_config.hpp"
#include "offnet/tensor.hpp"

namespace offnet {

namespace gpu {
struct Gpu;
}

// Intermediate maps, in PyTorch layout (1 x C x h x w), for debugging and per-stage parity.
using NetFeatures = std::map<std::string, Tensor>;

// A seeded random checkpoint with every published entry (see model/net/random_weights.cpp).
StateDict random_state_dict(const NetConfig& config, uint32_t seed);

// Throws an Error naming the problem when H or W is not a positive multiple of 32 or the input
// shapes are not 1 x 3 x H x W.
void check_network_inputs(const Tensor& rgb, const Tensor& sn);

class CpuNetwork {
public:
    explicit CpuNetwork(const StateDict& state);  // validates entries and shapes
    const NetConfig& config() const { return config_; }
    Tensor forward(const Tensor& rgb, const Tensor& sn, NetFeatures* features = nullptr) const;

private:
    const Tensor& w(const std::string& name) const;
    StateDict state_;
    NetConfig config_;
};

// A Vulkan device opened for the engine (owns the context and the pipeline cache).
class Engine {
public:
    explicit Engine(const DeviceOptions& options = {});
    ~Engine();
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;
    const DeviceInfo& device() const;
    gpu::Gpu& gpu();

private:
    std::unique_ptr<gpu::Gpu> gpu_;
};

struct StageTime {
    std::string stage;
    double ms;
};

struct GpuNetworkOptions {
    // stage_times() has one entry per op (GPU timestamps) instead of one per stage.
    bool profile = false;
    // Weights and activations stored as IEEE binary16 (read through RGBA16F texel views, written
    // as packed halves; all arithmetic and accumulation stay float32): half the memory traffic,
    // at a looser parity with PyTorch (tests/test_network.cpp states the bar). The stage-1
    // fusion's inputs and outputs, the images and the logits stay float32. Needs RGBA16F uniform
    // texel buffers (mandatory in Vulkan 1.0, checked); no fp16 shader feature.
    bool fp16_storage = false;
};

class GpuNetwork {
public:
    // Uploads the weights (decoder linears folded into the fusion conv, BatchNorm folded) and
    // records the whole forward pass for width x height once; forward() replays it.
    GpuNetwork(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options);
    GpuNetwork(Engine& engine, const StateDict& state, int width, int height, bool profile = false);
    ~GpuNetwork();
    GpuNetwork(const GpuNetwork&) = delete;
    GpuNetwork& operator=(const GpuNetwork&) = delete;

    const NetConfig& config() const;
    int width() const;
    int height() const;
    bool fp16_storage() const;
    Tensor forward(const Tensor& rgb, const Tensor& sn, NetFeatures* features = nullptr);
    // GPU timestamps of the last forward(), one entry per recorded stage.
    std::vector<StageTime> stage_times() const;
    uint64_t device_bytes() const;  // weights + activations held on the device
    // Floating-point operations (2 per multiply-add) per op label of the recording (the labels of
    // stage_times() with profile on; "decoder" for the decoder): for achieved GFLOP/s.
    std::map<std::string, double> op_flops() const;
    // Bytes each op must move at least (every tensor it reads, weights included, once, and every
    // tensor it writes, once), per label like op_flops(): for achieved GB/s.
    std::map<std::string, double> op_bytes() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace offnet
