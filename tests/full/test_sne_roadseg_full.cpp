// Full-size parity (label "full"): SNE-RoadSeg at 1280x704 (3.65 TFLOP per frame) with the seeded
// random weights of tests/test_sne_roadseg.cpp, CPU reference and device each against PyTorch 1.13
// (golden made at test time by scripts/golden/make_sne_roadseg_golden.py). Same bar as the small sizes
// (logits max abs 1e-3, NMSE 1e-8, class agreement >= 99.99% where the margin exceeds 2e-3).
// The device run also holds the memory bound: at most 2 GiB of device memory in fp32 (the
// weights are 805 MB), and the validation layers fail it if any binding exceeds the device's
// limits (the 288 MB level-1 concat is written in row chunks).
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include "support/golden.hpp"
#include "support/model_parity.hpp"

using namespace offnet;

namespace {

std::string golden() { return test::roadseg_golden("sne", 0, "1280x704", false) + "/1280x704"; }

}  // namespace

TEST(SneRoadSegFull, At1280x704Cpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden();
    test::check_model_against_torch(dir + "/../weights.pth", dir, true, false, test::full_size_bar());
}

TEST(SneRoadSegFull, At1280x704Gpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string dir = golden();
    test::check_model_against_torch(dir + "/../weights_legacy.pth", dir, false, true, test::full_size_bar());
}
