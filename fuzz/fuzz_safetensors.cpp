// Feeds a safetensors file to offnet::load_safetensors (reference/io/safetensors.cpp, with its JSON
// header through reference/io/json_reader.cpp). Findings: crashes, sanitizer reports, allocations
// beyond -rss_limit_mb, any exception other than offnet::Error, and entries whose values do not
// match their shape.
#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    return offnet_fuzz::fuzz_checkpoint_loader(data, size,
                                               [](const std::string& path, const offnet::EntryCheck& check) {
                                                   return offnet::load_safetensors(path, check);
                                               });
}
