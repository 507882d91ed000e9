// Uses only the installed public headers: lists devices and round-trips a tensor through .npy.
#include <offnet/device.hpp>
#include <offnet/tensor.hpp>

#include <cstdio>

int main() {
    auto devices = offnet::list_devices();
    std::printf("consumer: %zu Vulkan device(s)\n", devices.size());
    offnet::Tensor t = offnet::random_tensor({2, 3}, 1);
    offnet::save_npy("consumer.npy", t);
    offnet::Tensor u = offnet::load_npy("consumer.npy");
    if (u.data != t.data || devices.empty()) return 1;
    std::printf("consumer: ok\n");
    return 0;
}
