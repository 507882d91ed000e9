// Feeds a legacy (non-zip) torch.save file to offnet::load_torch_checkpoint, which hands it to
// reference/io/checkpoint_legacy.cpp (back-to-back pickles, then raw storages). Inputs that no longer
// sniff as legacy are skipped, so that the time goes to the legacy reader, not the zip one.
// Findings: crashes, sanitizer reports, allocations beyond -rss_limit_mb, any exception other than
// offnet::Error, and entries whose values do not match their shape.
#include <algorithm>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string head(reinterpret_cast<const char*>(data), std::min(size, offnet::kCheckpointSniffBytes));
    if (offnet::sniff_checkpoint_format(head) != offnet::CheckpointFormat::TorchLegacy) return 0;
    return offnet_fuzz::fuzz_checkpoint_loader(data, size,
                                               [](const std::string& path, const offnet::EntryCheck& check) {
                                                   return offnet::load_torch_checkpoint(path, check);
                                               });
}
