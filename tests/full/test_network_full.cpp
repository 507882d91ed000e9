// Full-size parity (label "full"): MiT-b2 at 1280x704 with random weights, CPU reference and
// lavapipe each against PyTorch 1.13 (golden made at test time by scripts/golden/make_net_golden.py).
// Bar (issue 3): max abs 1e-3 on the logits (relative 1e-3 too), NMSE 1e-8, argmax masks agree on
// >= 99.99% of pixels. Also checks that no binding exceeds the device's 128 MiB limit (the
// dispatcher would throw) and that device memory stays under 2 GiB.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include "offnet/network.hpp"
#include "support/golden.hpp"
#include "support/network_parity.hpp"

using namespace offnet;

namespace {
const test::Tolerance& kNetTol = offnet::tolerances::kLogits;
}

TEST(NetworkFull, B2At1280x704Cpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    test::check_network_against_torch(test::net_golden("b2", 1280, 704, 3), true, false, kNetTol, 0.9999);
}

TEST(NetworkFull, B2At1280x704Gpu) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    test::check_network_against_torch(test::net_golden("b2", 1280, 704, 3), false, true, kNetTol, 0.9999);
}

TEST(NetworkFull, B2At1280x704GpuFp16Storage) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    GpuNetworkOptions fp16;
    fp16.fp16_storage = true;
    test::check_network_against_torch(test::net_golden("b2", 1280, 704, 3), false, true, test::kFp16StorageTol,
                                      test::kFp16StorageArgmax, fp16);
}
