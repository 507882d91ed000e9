// Whole-network parity: CPU reference and Vulkan forward pass against PyTorch 1.13 on seeded
// random checkpoints written by scripts/golden/make_net_golden.py (torch.save of the state_dict of our
// own PyTorch definition with the published entry names), at small sizes for b1 and b2.
//
// Tolerance: logits are O(1) (std ~0.3 with these random weights) after ~20 float32 layers;
// reordered fp32 sums give ~1e-6 relative error per layer, and layernorms amplify it by
// 1/std of their input. The bar is the issue's: max abs 1e-3 (relative 1e-3), NMSE 1e-8, and the
// argmax masks agree on >= 99.99% of pixels.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include "offnet/error.hpp"
#include "offnet/network.hpp"
#include "support/golden.hpp"
#include "support/network_parity.hpp"

using namespace offnet;

namespace {
const test::Tolerance& kNetTol = offnet::tolerances::kLogits;

}

TEST(NetworkParity, B1SmallCpuAndGpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    test::check_network_against_torch(test::net_golden("b1", 96, 64, 0), true, true, kNetTol, 0.9999);
}

TEST(NetworkParity, B2SmallCpuAndGpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    test::check_network_against_torch(test::net_golden("b2", 128, 96, 1), true, true, kNetTol, 0.9999);
}

TEST(NetworkParity, B1NonSquareGpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    test::check_network_against_torch(test::net_golden("b1", 160, 32, 2), false, true, kNetTol, 0.9999);
}

TEST(NetworkParity, B2SmallGpuFp16Storage) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    GpuNetworkOptions fp16;
    fp16.fp16_storage = true;
    test::check_network_against_torch(test::net_golden("b2", 128, 96, 1), false, true, test::kFp16StorageTol,
                                      test::kFp16StorageArgmax, fp16);
}

TEST(Network, RejectsSizesThatAreNotMultiplesOf32) {
    Tensor rgb({1, 3, 70, 96}), sn({1, 3, 70, 96});
    try {
        check_network_inputs(rgb, sn);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("multiple of 32"), std::string::npos) << e.what();
    }
    Tensor bad({1, 4, 64, 64});
    EXPECT_THROW(check_network_inputs(bad, bad), Error);
    EXPECT_THROW(check_network_inputs(Tensor({1, 3, 64, 64}), Tensor({1, 3, 64, 96})), Error);
}

// Device memory of OFF-Net b2 at 1280x704 in fp32 (issue 17: <= 400 MiB, from 613 MiB when every
// stage had scratch buffers of its own). The stages' scratch of one role shares one buffer, the
// decoder's z reuses the fc1 role's, the stream sum reuses image_tokens; parity at this size with
// that reuse is tests/full/test_network_full.cpp. Lower bound: more than half the checkpoint's fp32
// bytes (folding drops some entries) plus the two stage-1 outputs that must both be alive.
TEST(NetworkMemory, B2At1280x704FitsIn400MiB) {
    const StateDict state = random_model_state("offnet-b2", 3);
    GpuNetwork net(test::test_engine(), state, 1280, 704);
    const double mib = net.device_bytes() / 1048576.0;
    std::printf("[memory] OFF-Net b2 1280x704 fp32: %.1f MiB on the device\n", mib);
    EXPECT_LE(mib, 400.0);
    double weights = 0;
    for (const auto& [name, t] : state.tensors) weights += double(t.numel()) * 4;
    EXPECT_GT(net.device_bytes(), 0.5 * weights + 2.0 * 320 * 176 * 64 * 4);
}
