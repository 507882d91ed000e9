// Whole-model parity against PyTorch for any offnet::Model (tests/test_sne_roadseg.cpp and the
// full-size tests): the checkpoint, inputs and logits come from a golden folder written by a repo
// script (make_sne_roadseg_golden.py layout: rgb.npy, another.npy, logits.npy, <feature>.npy).
#pragma once
#include <string>

#include "offnet/model.hpp"
#include "support/compare.hpp"

namespace offnet::test {

struct ModelParityBar {
    Tolerance logits;               // the logits' bar
    Tolerance features;             // intermediate maps present in both (x1_0 .. x5_0, x1_1 .. x1_4)
    double min_margin = 2e-3;       // pixels whose reference |logit1 - logit0| exceeds this ...
    double min_agreement = 0.9999;  // ... agree on the class in at least this fraction
    // Fraction of logits allowed outside `logits`' abs-or-rel bound (0: none; FuseNet at full size,
    // where pooling near-ties flip, see tests/full/test_fusenet_full.cpp).
    double max_violation_fraction = 0;
    bool features_expected = true;  // the golden has intermediate maps (not at full size)
    uint64_t max_device_bytes = 0;  // when set, the device model must hold at most this
};

// The full-size (1280x704) bar of every CNN: the small sizes' fp32 bar (logits max abs 1e-3,
// NMSE 1e-8, class agreement >= 99.99% where the margin exceeds 2e-3), no intermediate maps in the
// golden, and at most 2 GiB of device memory (the bound; the weights are 805 MB for
// SNE-RoadSeg, 177 MB for FuseNet).
inline ModelParityBar full_size_bar() {
    ModelParityBar bar{{1e-3, 0.0, 1e-8}, {1e-3, 1e-3, 1e-8}, 2e-3, 0.9999};
    bar.features_expected = false;
    bar.max_device_bytes = uint64_t(2) << 30;
    return bar;
}

// Fraction of the pixels whose reference margin exceeds `min_margin` where the classes (argmax,
// ties to class 0) agree; `counted` gets their number.
double class_agreement_where_decided(const Tensor& got, const Tensor& want, double min_margin, int64_t* counted);

// Runs the CPU reference (cpu) and/or the device model (gpu) of `weights` on size_dir/rgb.npy
// and another.npy and checks them against size_dir/logits.npy (and features) with `bar`.
void check_model_against_torch(const std::string& weights, const std::string& size_dir, bool cpu, bool gpu,
                               const ModelParityBar& bar, const GpuNetworkOptions& gpu_options = {});

}  // namespace offnet::test
