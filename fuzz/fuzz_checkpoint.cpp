// Feeds any file to offnet::load_checkpoint (model/io/state_dict.cpp), which sniffs the format and
// hands it to the torch zip, legacy torch or safetensors reader: the entry point the CLI uses.
// Seeded with all three formats. Findings: crashes, sanitizer reports, allocations beyond
// -rss_limit_mb, any exception other than offnet::Error, and entries whose values do not match
// their shape.
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    const std::string& path = input.path();
    offnet::StateDict state;
    try {
        state = offnet::load_checkpoint(path, offnet_fuzz::shapes_only_check());
    } catch (const offnet::Error&) {
        return 0;
    }
    offnet_fuzz::check_state_dict(state);
    return 0;
}
