// Feeds a safetensors file to offnet::load_safetensors (model/io/safetensors.cpp, with its JSON
// header through model/io/json_reader.cpp). Findings: crashes, sanitizer reports, allocations
// beyond -rss_limit_mb, any exception other than offnet::Error, and entries whose values do not
// match their shape.
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    const std::string& path = input.path();
    offnet::StateDict state;
    try {
        state = offnet::load_safetensors(path, offnet_fuzz::shapes_only_check());
    } catch (const offnet::Error&) {
        return 0;
    }
    offnet_fuzz::check_state_dict(state);
    return 0;
}
