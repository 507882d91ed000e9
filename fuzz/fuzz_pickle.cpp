// Feeds pickle bytes straight to the allow-listed pickle machine (reference/io/pickle_reader.cpp) with
// the torch hooks (checkpoint_torch.cpp), then takes every dict it yields through find_state_dict
// and collect_state_dict as the zip and legacy readers do, with storages cut from a fixed 4 KiB
// buffer. That reaches the tensor-view checks (offsets, strides, overlaps) which the CRCs of a zip
// hide from byte mutation. An input is one pickle (a data.pkl), or, when it starts with the legacy
// magic number, the pickles of a legacy file back to back (with the legacy persistent id).
// Findings: crashes, sanitizer reports (stack overflow included), allocations beyond
// -rss_limit_mb, any exception other than offnet::Error, and entries whose values do not match
// their shape.
#include <algorithm>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "reference/io/pickle_reader.hpp"
#include "reference/io/torch_pickle.hpp"

namespace {

using namespace offnet;

const std::string kWhere = "fuzz.pkl";
constexpr int kMaxPickles = 8;  // a legacy file has 5

// Each storage gets min(declared bytes, 4 KiB) of a patterned buffer, so that views can both fit
// and overrun it.
class FixedStorages : public torch_io::StorageSource {
public:
    explicit FixedStorages(const torch_io::TorchHooks& hooks) : hooks_(hooks) {
        for (size_t i = 0; i < sizeof buffer_; ++i) buffer_[i] = static_cast<char>(i * 37);
    }
    std::string_view load(size_t index, const std::string&) override {
        const torch_io::StorageRef& s = hooks_.storages[index];
        const uint64_t cap = sizeof buffer_ / static_cast<uint64_t>(s.type->element_size);
        const uint64_t numel = std::min(static_cast<uint64_t>(s.numel), cap);
        return {buffer_, static_cast<size_t>(numel) * static_cast<size_t>(s.type->element_size)};
    }
    std::string name(size_t index) const override { return hooks_.storages[index].key; }

private:
    const torch_io::TorchHooks& hooks_;
    char buffer_[4096];
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string bytes(reinterpret_cast<const char*>(data), size);
    size_t pos = 0;
    bool legacy = false;
    // The magic number itself is a 10-byte LONG1 that the machine refuses: the legacy reader skips it.
    if (const size_t magic = torch_io::legacy_magic_length(bytes.substr(0, kCheckpointSniffBytes))) {
        legacy = true;
        pos = magic + 1;
    }
    pickle::Arena arena;
    torch_io::TorchHooks hooks(kWhere, legacy ? torch_io::PidForm::Legacy : torch_io::PidForm::Zip);
    for (int i = 0; i < kMaxPickles && pos < bytes.size(); ++i) {
        const pickle::Value* root = nullptr;
        try {
            root = pickle::read_pickle(bytes, pos, hooks, arena, kWhere);
        } catch (const Error&) {
            break;
        }
        FUZZ_CHECK(root != nullptr && pos <= bytes.size());
        if (!root->is(pickle::Kind::Dict)) continue;
        StateDict state;
        try {
            state = torch_io::guard_allocations(kWhere, [&] {
                FixedStorages storages(hooks);
                return torch_io::collect_state_dict(torch_io::find_state_dict(root, kWhere), hooks, storages, kWhere,
                                                    kWhere, offnet_fuzz::shapes_only_check());
            });
        } catch (const Error&) {
            continue;
        }
        offnet_fuzz::check_state_dict(state);
    }
    return 0;
}
