// Vulkan forward pass of FuseNet: its node list (fusenet_nodes.cpp) run by the planner
// (graph::PlannedModel). Token maps [h*w, C] throughout; every conv in its form
// (blocks::choose_conv_form, with fusenet::conv_use's rules: a vec4 implicit GEMM or Winograd)
// with its BatchNorm folded and ReLU in the epilogue; the RGB block's last conv also does the
// fusion in its epilogue, (relu(conv) + depth_k) / 2, in place over the depth map. The 2x2 pools
// of the RGB stream record each maximum's window offset in 2 bits (maxpool2x2_indices); the
// decoder never stores an unpooled map: each block's first conv reads the unpooled input as it
// reads its input (conv2d_unpool2's im2col, conv2d_winograd_unpool2's input transform). Maps of
// 64 channels at full resolution (231 MB at 1280x704) are written in row chunks by the GEMM
// dispatcher (no binding past the device's maxStorageBufferRange). Buffers: the planner's, by
// liveness.
#include "model/fusenet/fusenet_arch.hpp"
#include "model/fusenet/fusenet_models.hpp"
#include "model/fusenet/fusenet_nodes.hpp"
#include "model/graph/planned_model.hpp"
#include "model/net/engine_gpu.hpp"
#include "offnet/error.hpp"

namespace offnet::fusenet {
namespace {

class FuseNetGpu : public graph::PlannedModel {
public:
    FuseNetGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options);
    const ModelInfo& info() const override { return info_; }
    int width() const override { return width_; }
    int height() const override { return height_; }
    bool fp16_storage() const override { return false; }
    Tensor forward(const Tensor& rgb, const Tensor& depth, ModelFeatures* features) override;

private:
    ModelInfo info_;
    int width_, height_;
    NodeListIo io_;
};

FuseNetGpu::FuseNetGpu(Engine& engine, const StateDict& state, int width, int height, const GpuNetworkOptions& options)
    : PlannedModel(engine_gpu(engine), options.profile), info_(model_info(state)), width_(width), height_(height) {
    validate_state_dict(state);
    info_.check_size(width, height);
    require(!options.fp16_storage, "fp16 storage is not implemented for FuseNet (its pooling indices and fused "
                                   "epilogues are float32-only); run it without --fp16-storage");
    build(node_list(info_.num_classes, width, height, &io_), state);
}

Tensor FuseNetGpu::forward(const Tensor& rgb, const Tensor& depth, ModelFeatures* features) {
    (void)features;  // intermediate maps are compared by offnet validate's per-conv rows
    info_.check_inputs(rgb, depth);
    require(rgb.shape[2] == height_ && rgb.shape[3] == width_,
            "FuseNet on the device was recorded for " + std::to_string(width_) + "x" + std::to_string(height_) +
                ", got input " + rgb.shape_str());
    upload(io_.rgb, rgb);
    upload(io_.depth, depth);
    run();
    return download_tokens(io_.logits, height_, width_, info_.num_classes);
}

}  // namespace

std::unique_ptr<DeviceModel> make_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options) {
    return std::make_unique<FuseNetGpu>(engine, state, width, height, options);
}

}  // namespace offnet::fusenet
