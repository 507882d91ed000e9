// Vulkan forward pass of SNE-RoadSeg / RoadSeg: its node list (roadseg_nodes.cpp) run by the
// planner (graph::PlannedModel). Every map is a token map [h*w, C] (channel fastest). Every conv
// runs in its form (blocks::choose_conv_form: a vec4 implicit GEMM or Winograd) with its
// BatchNorm folded in, and its epilogue does the rest of the layer: the Bottleneck's shortcut add
// and ReLU, and the stream fusion (+ the other stream after the ReLU), so no separate add or
// BatchNorm pass exists. Concatenations are channel slices of one map per decoder level; outputs
// larger than one storage binding (the 288 MB level-1 map at 1280x704) are written in row chunks
// by the GEMM dispatcher. Buffers: the planner's, by liveness.
#include "model/graph/planned_model.hpp"
#include "model/net/engine_gpu.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"
#include "model/sne_roadseg/roadseg_nodes.hpp"
#include "offnet/error.hpp"

namespace offnet::roadseg {
namespace {

class RoadSegGpu : public graph::PlannedModel {
public:
    RoadSegGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options);
    const ModelInfo& info() const override { return info_; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool fp16_storage() const override { return storage_ == gpu::Storage::F16; }
    Tensor forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features) override;

private:
    static gpu::Storage storage_for(Engine& engine, const GpuNetworkOptions& options);
    ModelInfo info_;
    int width_, height_;
    gpu::Storage storage_;
    NodeListIo io_;
};

gpu::Storage RoadSegGpu::storage_for(Engine& engine, const GpuNetworkOptions& options) {
    if (!options.fp16_storage) return gpu::Storage::F32;
    require(engine_gpu(engine).ctx.supports_uniform_texel_format(VK_FORMAT_R16G16B16A16_SFLOAT),
            "fp16 storage: device '" + engine.device().name + "' cannot read RGBA16F texel buffers");
    return gpu::Storage::F16;
}

RoadSegGpu::RoadSegGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options)
    : PlannedModel(engine_gpu(engine), options.profile), info_(model_info(state)), width_(width), height_(height),
      storage_(storage_for(engine, options)) {
    validate_state_dict(state, info_.kind == ModelKind::RoadSegDepth);
    info_.check_size(width, height);
    build(node_list(width, height, info_.second_channels, storage_, &io_), state);
}

Tensor RoadSegGpu::forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features) {
    info_.check_inputs(rgb, second);
    require(rgb.shape[2] == height_ && rgb.shape[3] == width_,
            info_.name + " on the device was recorded for " + std::to_string(width_) + "x" + std::to_string(height_) +
                ", got input " + rgb.shape_str());
    upload(io_.rgb, rgb);
    upload(io_.second, second);
    run();
    if (features) {
        for (int L = 1; L <= 5; ++L) {
            const Tensor level = download_map(io_.x[L][0]);  // once for the level's nodes
            const int nodes = L == 5 ? 0 : kLevelNodes[L];
            for (int j = 0; j <= nodes; ++j)
                (*features)["x" + std::to_string(L) + "_" + std::to_string(j)] =
                    tokens_to_chw(level, io_.x[L][j], height_ >> L, width_ >> L, kLevelChannels[L]);
        }
    }
    return download_tokens(io_.logits, height_, width_, info_.num_classes);
}

}  // namespace

std::unique_ptr<DeviceModel> make_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options) {
    return std::make_unique<RoadSegGpu>(engine, state, width, height, options);
}

}  // namespace offnet::roadseg
