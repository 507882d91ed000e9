// Portability check (`offnet validate`): every stage of the sensor pipeline and every layer of
// the network run on a device and on the CPU reference with the same inputs; one row each.
#pragma once
#include <string>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/export.hpp"
#include "offnet/network.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct ValidationRow {
    std::string name;  // e.g. "block2.3.attn.attention", "frame.normals", "network.logits"
    double max_abs = 0, max_rel = 0, nmse = 0;
    double tol_abs = 0, tol_rel = 0, tol_nmse = 0;  // pass: |d| <= tol_abs + tol_rel*|ref| everywhere, nmse <= tol_nmse
    int64_t violations = 0;
    bool passed = false;
    std::string tolerance;  // the named tolerance (core/tolerances.hpp), "" for ad-hoc bounds
    // The share of the tolerance used by the worst element or by the NMSE, whichever is larger:
    // <= 1 passes (a portability report colours its cells by it).
    double margin = 0;
    std::string variant;    // the shader variants the row's dispatches used ("a+b"), "" where not recorded
    double device_ms = -1;  // the op's device time (best of ValidationOptions::timing_repeats), -1: not measured
};

struct ValidationOptions {
    // fp16 storage: the ops that have "_f16" variants run on binary16 inputs and store binary16
    // outputs (held to tolerances::kFp16Op, against the reference on the same rounded inputs), and
    // the whole network runs with GpuNetworkOptions::fp16_storage. Ops without an fp16 form have no
    // row; a network without one (FuseNet) throws offnet::Error.
    bool fp16_storage = false;
    // Submissions of each op's command buffer; its time is the fastest (the first pays cold caches).
    int timing_repeats = 3;
};

// Compares `got` with `want` under an abs-or-rel + NMSE tolerance (the rules of the library's one
// comparison: a NaN or infinity matches only the same value in the reference; shapes must match
// up to leading 1s, a mismatch fails every element).
ValidationRow compare_tensors(const std::string& name, const Tensor& got, const Tensor& want, double tol_abs,
                              double tol_rel, double tol_nmse);

// Every layer of every block (real weights of `state`, seeded random inputs of the shapes the
// network has at width x height), then the whole network's logits.
std::vector<ValidationRow> validate_network(Engine& engine, const StateDict& state, int width, int height,
                                            const ValidationOptions& options = {});

// The sensor pipeline of one ORFD frame (image, dense depth PNG, calib) on the device and the CPU.
std::vector<ValidationRow> validate_frame(Engine& engine, const std::string& image, const std::string& depth,
                                          const std::string& calib, int net_width, int net_height);

}  // namespace offnet
OFFNET_PUBLIC_END
