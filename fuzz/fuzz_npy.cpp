// Feeds a .npy file to offnet::load_npy (core/tensor.cpp). Findings: crashes, sanitizer reports,
// allocations beyond -rss_limit_mb (a small header claiming a huge shape), any exception other
// than offnet::Error, and a loaded tensor whose data does not match its shape.
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    const std::string& path = input.path();
    offnet::Tensor t;
    try {
        t = offnet::load_npy(path);
    } catch (const offnet::Error&) {
        return 0;
    }
    offnet_fuzz::check_tensor(t);
    return 0;
}
