// Full-size parity (label "full"): FuseNet at 1280x704 (1.65 TFLOP per frame) with the seeded
// random weights of tests/test_fusenet.cpp, CPU reference and device each against PyTorch 1.13
// (golden made at test time by scripts/make_fusenet_golden.py). Same bar as the small sizes
// (logits max abs 1e-3, NMSE 1e-8, class agreement >= 99.99% where the margin exceeds 2e-3). The
// device run also holds the memory bound: at most 2 GiB of device memory (the 64-channel maps at
// full resolution are 231 MB each and are written in row chunks: the validation layers fail the
// run if any binding exceeds the device's limits).
#include <gtest/gtest.h>

#include "support/golden.hpp"
#include "support/model_parity.hpp"

using namespace offnet;

namespace {

std::string golden() { return test::fusenet_golden(0, "1280x704", false) + "/1280x704"; }

}  // namespace

TEST(FuseNetFull, At1280x704Cpu) {
    if (!test::python_torch_available()) GTEST_SKIP() << "python3-torch missing";
    const std::string dir = golden();
    test::check_model_against_torch(dir + "/../weights.pth", dir, true, false, test::full_size_bar());
}

TEST(FuseNetFull, At1280x704Gpu) {
    if (!test::python_torch_available()) GTEST_SKIP() << "python3-torch missing";
    const std::string dir = golden();
    test::check_model_against_torch(dir + "/../weights_legacy.pth", dir, false, true, test::full_size_bar());
}
