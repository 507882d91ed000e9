// Feeds any file to offnet::load_checkpoint (reference/io/state_dict.cpp), which sniffs the format and
// hands it to the torch zip, legacy torch or safetensors reader: the entry point the CLI uses.
// Seeded with all three formats. Findings: crashes, sanitizer reports, allocations beyond
// -rss_limit_mb, any exception other than offnet::Error, and entries whose values do not match
// their shape.
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return offnet_fuzz::fuzz_checkpoint_loader(data, size,
                                               [](const std::string& path, const offnet::EntryCheck& check) {
                                                   return offnet::load_checkpoint(path, check);
                                               });
}
