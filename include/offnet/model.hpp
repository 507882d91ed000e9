// One interface for every network of the ORFD benchmark. A checkpoint's entries say which
// architecture it is (identify_model); the model then runs on the CPU reference (load_cpu_model)
// or on a Vulkan device (load_device_model) with the same two inputs:
//   rgb    1 x 3 x H x W, RGB in [0, 1]
//   second 1 x C x H x W: surface normals (C = 3) or depth (C = 1), as ModelInfo::second_input
// and returns logits 1 x classes x H/d x W/d (d = ModelInfo::output_divisor). H and W must be
// positive multiples of ModelInfo::size_multiple.
#pragma once
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/device.hpp"
#include "offnet/export.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

namespace gpu {
struct Gpu;
}

// A Vulkan device opened for the engine (owns the context and the pipeline cache).
class Engine {
public:
    explicit Engine(const DeviceOptions& options = {});
    ~Engine();
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;
    const DeviceInfo& device() const;
    // The device was lost (VK_ERROR_DEVICE_LOST): every further use of this engine, and of the
    // models and pipelines made on it, throws DeviceLost; destroy them and make a new Engine.
    bool lost() const;

private:
    friend gpu::Gpu& engine_gpu(Engine& engine);  // the library's access (model/net/engine_gpu.hpp)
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

enum class ModelKind { OffNet, SneRoadSeg, RoadSegDepth, FuseNet };
enum class SecondInput { Normals, Depth };

// A row of the ORFD paper's comparison table (percent).
struct PaperRow {
    double accuracy, precision, recall, f_score, iou;
};

struct ModelInfo {
    ModelKind kind = ModelKind::OffNet;
    std::string name;          // "OFF-Net (MiT-b2)", "SNE-RoadSeg", "RoadSeg (depth input)"
    std::string architecture;  // short id: "offnet-b2", "sne-roadseg", "roadseg-depth"
    // What the tools and Python read instead of branching on `kind` (a lint check refuses a
    // ModelKind branch under apps/ and python/):
    std::string short_name;                // the name --variant takes: "b2", "sne-roadseg", "roadseg-depth", "fusenet"
    std::string family;                    // "offnet", "sne-roadseg", "roadseg-depth", "fusenet" (Python's Model.kind)
    std::string paper_name;                // its label in the ORFD paper's table: "OFF-Net", "SNE-RoadSeg", "FuseNet"
    bool fp16_storage = true;              // GpuNetworkOptions::fp16_storage is implemented for it
    bool sparse_depth_by_default = false;  // DepthInput::Auto gives it sparse depth (FuseNet, as ORFD's code)
    bool kitti_sne_masks_up = false;       // on KITTI its normals mask Y <= 0, as its published SNE does
    SecondInput second_input = SecondInput::Normals;
    int second_channels = 3;
    int size_multiple = 32;
    int min_size = 32;       // smallest width and height (FuseNet: 32 for its five 2x2 poolings)
    int output_divisor = 4;  // logits are H/d x W/d
    int num_classes = 2;
    int64_t parameters = 0;             // learnable parameters (BatchNorm buffers excluded)
    std::optional<PaperRow> paper_row;  // the model's row in the ORFD paper's table, if any
    // A depth model the paper scored on dense depth too (OFF-Net b2-depth): that row and its
    // label, for a run on dense depth (paper_row is then the sparse-depth one).
    std::optional<PaperRow> dense_depth_paper_row;
    std::string dense_depth_paper_name;

    // "normals" or "depth"; the CLI flag that gives it ("--sn" or "--depth").
    std::string second_input_name() const { return second_input == SecondInput::Normals ? "normals" : "depth"; }
    std::string second_input_flag() const { return second_input == SecondInput::Normals ? "--sn" : "--depth"; }
    // Error naming the model and its rule when width x height is not a size it can take.
    void check_size(int width, int height) const;
    // Error naming the input when rgb / second are not the shapes above.
    void check_inputs(const Tensor& rgb, const Tensor& second) const;
};

// Reads the architecture off the entries (OFF-Net b1..b5 and its ablation variants, SNE-RoadSeg,
// RoadSeg with depth, FuseNet) and checks that the checkpoint holds exactly that architecture's
// entries with their shapes. A checkpoint of no known shape is an Error naming what it found and
// the architectures known.
ModelInfo identify_model(const StateDict& state);
// Every registry row's ids: "offnet-b1".."offnet-b5", the ablation variants ("offnet-b2-s1", ...),
// "sne-roadseg", "roadseg-depth", "fusenet".
std::vector<std::string> known_architectures();
// What identify_model() says of a checkpoint of `architecture` (one of known_architectures()),
// from its entries' names and shapes alone, no weights made: for help texts and checks that list
// what each network takes. Error for an unknown name.
ModelInfo architecture_info(const std::string& architecture);
// A seeded random checkpoint of a known architecture (benchmarks and validate without weights).
StateDict random_model_state(const std::string& architecture, uint32_t seed);

// Intermediate maps by name, in PyTorch layout (1 x C x h x w); which names depends on the model.
using ModelFeatures = std::map<std::string, Tensor>;

// The CPU reference of a model: literal PyTorch semantics (BatchNorm as BatchNorm, concat as
// concat), no folding; what the device path is checked against.
class Model {
public:
    virtual ~Model() = default;
    virtual const ModelInfo& info() const = 0;
    virtual Tensor forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features = nullptr) const = 0;
};

// A model uploaded to a Vulkan device for one input size, its forward pass recorded once.
class DeviceModel {
public:
    virtual ~DeviceModel() = default;
    virtual const ModelInfo& info() const = 0;
    virtual int width() const = 0;
    virtual int height() const = 0;
    virtual bool fp16_storage() const = 0;
    virtual Tensor forward(const Tensor& rgb, const Tensor& second, ModelFeatures* features = nullptr) = 0;
    // GPU timestamps of the last forward(): one entry per stage, or per op with profile on.
    virtual std::vector<StageTime> stage_times() const = 0;
    virtual uint64_t device_bytes() const = 0;  // weights + activations held on the device
    // FLOPs (2 per multiply-add) and minimum bytes moved per label of stage_times().
    virtual std::map<std::string, double> op_flops() const = 0;
    virtual std::map<std::string, double> op_bytes() const = 0;
    // The FLOPs the kernels execute, per label like op_flops(): fewer where a conv runs as
    // Winograd (its GEMMs' multiply-adds; the transforms' few adds are not counted). op_flops()
    // counts every conv as the direct one, so FLOPs over time is the effective rate.
    virtual std::map<std::string, double> op_executed_flops() const { return op_flops(); }
    // The shader variants each label of stage_times() dispatched ("a, b"); with profile on, per
    // layer, so a caller sees the form each conv took. Empty where a model does not record them.
    virtual std::vector<std::pair<std::string, std::string>> stage_variants() const { return {}; }
};

std::unique_ptr<Model> load_cpu_model(const StateDict& state);
std::unique_ptr<DeviceModel> load_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options = {});

}  // namespace offnet
OFFNET_PUBLIC_END
