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
    std::string tolerance;  // the named tolerance (model/core/tolerances.hpp), "" for ad-hoc bounds
};

// Compares `got` with `want` under an abs-or-rel + NMSE tolerance (the rules of the library's one
// comparison: a NaN or infinity matches only the same value in the reference; shapes must match
// up to leading 1s, a mismatch fails every element).
ValidationRow compare_tensors(const std::string& name, const Tensor& got, const Tensor& want, double tol_abs,
                              double tol_rel, double tol_nmse);

// Every layer of every block (real weights of `state`, seeded random inputs of the shapes the
// network has at width x height), then the whole network's logits.
std::vector<ValidationRow> validate_network(Engine& engine, const StateDict& state, int width, int height);

// The sensor pipeline of one ORFD frame (image, dense depth PNG, calib) on the device and the CPU.
std::vector<ValidationRow> validate_frame(Engine& engine, const std::string& image, const std::string& depth,
                                          const std::string& calib, int net_width, int net_height);

}  // namespace offnet
OFFNET_PUBLIC_END
