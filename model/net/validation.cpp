// offnet validate: layer-by-layer device-vs-CPU comparison. Each layer gets seeded random inputs
// of its real shape and its real weights, so one faulty shader shows up by name, not as a drift
// of the final logits. The layers' rows and the whole network's bar are the registry row's
// (model_registry.hpp); the frame's rows are the sensor pipeline's.
#include <algorithm>

#include "model/net/model_registry.hpp"
#include "model/net/timed_run.hpp"
#include "model/net/validation_row.hpp"
#include "offnet/error.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/validation.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet {

ValidationRow compare_tensors(const std::string& name, const Tensor& got, const Tensor& want, double tol_abs,
                              double tol_rel, double tol_nmse) {
    return validation_row(name, got, want, check::Tolerance{tol_abs, tol_rel, tol_nmse});
}

ValidationRow validation_row(const std::string& name, const Tensor& got, const Tensor& want,
                             const check::Tolerance& tol) {
    const check::Comparison c = check::compare(got, want, tol);
    ValidationRow r{name,    c.max_abs, c.max_rel,    c.nmse,        tol.abs,
                    tol.rel, tol.nmse,  c.violations, c.passed(tol), tol.name};
    r.margin = c.margin(tol);
    return r;
}

namespace tol = tolerances;  // every row's bar is a named entry of core/tolerances.hpp

std::vector<ValidationRow> validate_network(Engine& engine, const StateDict& state, int width, int height,
                                            const ValidationOptions& options) {
    const ModelInfo info = identify_model(state);
    info.check_size(width, height);
    require(!options.fp16_storage || info.fp16_storage,
            "validate: fp16 storage is not implemented for " + info.name +
                " (its pooling indices and fused epilogues are float32-only)");
    std::vector<ValidationRow> rows = validate_layers(engine, state, width, height, options);
    // The whole network: the device model (folded layers, fused epilogues) vs the literal CPU one.
    const Tensor rgb = random_tensor({1, 3, height, width}, 101, 0.0f, 1.0f);
    const Tensor second = info.second_input == SecondInput::Depth
                              ? random_tensor({1, 1, height, width}, 102, 0.0f, 0.3f)
                              : random_tensor({1, 3, height, width}, 102, -1.0f, 1.0f);
    GpuNetworkOptions net_options;
    net_options.fp16_storage = options.fp16_storage;
    auto device_model = load_device_model(engine, state, width, height, net_options);
    const Tensor got = device_model->forward(rgb, second);
    const Tensor want = load_cpu_model(state)->forward(rgb, second);
    // The faster of two forwards (timing_repeats >= 2): a driver may compile pipelines at their first
    // dispatch (Mesa 25's lavapipe appears to), which the first one's timestamps would include.
    TimedRun timing;
    timing.variants = "whole network";
    for (int run = 0; run < std::min(2, options.timing_repeats); ++run) {
        if (run > 0) device_model->forward(rgb, second);
        const std::vector<StageTime> stages = device_model->stage_times();
        double ms = 0;
        for (const StageTime& t : stages) ms += t.ms;
        if (!stages.empty()) timing.ms = timing.ms < 0 ? ms : std::min(timing.ms, ms);
    }
    const check::Tolerance& bar = network_logits_bar(state, options.fp16_storage);
    rows.push_back(timed_row(validation_row("network.logits", got, want, bar), timing));
    return rows;
}

std::vector<ValidationRow> validate_frame(Engine& engine, const std::string& image, const std::string& depth_path,
                                          const std::string& calib, int net_width, int net_height) {
    ImageU8 rgb = read_rgb(image);
    Tensor depth = read_depth_png(depth_path, 256.0f);
    FrameConfig cfg;
    cfg.width = rgb.width;
    cfg.height = rgb.height;
    cfg.intrinsics = read_orfd_calib(calib).intrinsics();
    cfg.net_width = net_width;
    cfg.net_height = net_height;
    FrameInputs in;
    in.dense_depth = &depth;
    in.rgb = &rgb;
    FramePipeline gp(engine, cfg);
    FrameResults g = gp.run(in, true);
    FrameResults c = CpuFramePipeline(cfg).run(in, true);
    std::vector<ValidationRow> rows;
    // Each row's device time and variants are its stage's (timestamp span, dispatches).
    const auto timed = [&](ValidationRow row, const char* stage) {
        for (const StageTime& t : g.stage_times)
            if (t.stage == stage) row.device_ms = t.ms;
        if (auto v = g.stage_variants.find(stage); v != g.stage_variants.end()) row.variant = v->second;
        rows.push_back(std::move(row));
    };
    // SNE: the driver's atan/sin/cos vs libm: 1e-4 abs (the spec bar), NMSE 1e-8.
    timed(validation_row("frame.normals", g.normals, c.normals, tol::kSneNormals), "sne");
    // uint8 resize reproduces OpenCV's fixed point: within 1/255; normals resize 1e-5.
    timed(validation_row("frame.rgb", g.rgb, c.rgb, tol::kRgbResize), "prepare_rgb");
    timed(validation_row("frame.sn", g.sn, c.sn, tol::kNormalsResize), "resize_sn");
    return rows;
}

}  // namespace offnet
