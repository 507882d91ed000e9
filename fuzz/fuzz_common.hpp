// Shared by the fuzz targets. Parsers that take a path get the input as a scratch file, in
// $OFFNET_FUZZ_SCRATCH (scripts/ci/fuzz.sh points it at a folder it removes afterwards), else
// /dev/shm, else $TMPDIR. Only offnet::Error is an expected failure: every other exception escapes
// LLVMFuzzerTestOneInput, and libFuzzer reports it (as a "deadly signal" from std::terminate) like
// a crash.
#pragma once
#include <unistd.h>
#include <array>
#include <cmath>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"
#include "offnet/tensor.hpp"

// A broken invariant on a successful parse: a finding like a crash.
#define FUZZ_CHECK(cond)                                                                       \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
            std::abort();                                                                      \
        }                                                                                      \
    } while (0)

namespace offnet_fuzz {

inline std::string scratch_dir() {
    const char* chosen = std::getenv("OFFNET_FUZZ_SCRATCH");
    if (chosen && *chosen) return chosen;
    if (access("/dev/shm", W_OK) == 0) return "/dev/shm";
    const char* tmp = std::getenv("TMPDIR");
    return tmp && *tmp ? tmp : "/tmp";
}

// The input as a file, for the parsers that take a path: one name per process (libFuzzer's -fork
// runs several), written on construction and removed on destruction. A crash leaves it behind,
// hence the scratch folder.
class InputFile {
public:
    InputFile(const uint8_t* data, size_t size) : path_(scratch_dir() + "/offnet-fuzz-" + std::to_string(getpid())) {
        FILE* f = std::fopen(path_.c_str(), "wb");
        if (!f || (size && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
            std::perror(path_.c_str());
            std::abort();  // the harness cannot run: not a parser finding
        }
    }
    ~InputFile() { unlink(path_.c_str()); }
    InputFile(const InputFile&) = delete;
    InputFile& operator=(const InputFile&) = delete;
    const std::string& path() const { return path_; }

private:
    std::string path_;
};

inline void check_tensor(const offnet::Tensor& t) {
    FUZZ_CHECK(static_cast<int64_t>(t.data.size()) == offnet::shape_numel(t.shape));
}

// An EntryCheck for the loaders (offnet/checkpoint.hpp) that checks what it is promised: shapes
// only, no data yet, no negative dimension. It never refuses, so the loaders go on to the data.
inline offnet::EntryCheck shapes_only_check() {
    return [](const offnet::StateDict& shapes) {
        for (const auto& kv : shapes.tensors) {
            FUZZ_CHECK(kv.second.data.empty());
            for (int64_t d : kv.second.shape) FUZZ_CHECK(d >= 0);
        }
        for (const auto& kv : shapes.int64_shapes)
            for (int64_t d : kv.second) FUZZ_CHECK(d >= 0);
    };
}

// What every reader of a StateDict relies on: each entry's values match its shape.
inline void check_state_dict(const offnet::StateDict& state) {
    for (const auto& kv : state.tensors) check_tensor(kv.second);
    for (const auto& kv : state.int64s) {
        FUZZ_CHECK(!state.tensors.count(kv.first));
        FUZZ_CHECK(static_cast<int64_t>(kv.second.size()) == offnet::shape_numel(state.int64_shape(kv.first)));
    }
}

// The body of every checkpoint target: the input as a file, `load(path, shapes_only_check())`,
// offnet::Error is an expected refusal, and a successful load must pass check_state_dict.
template <class Loader>
int fuzz_checkpoint_loader(const uint8_t* data, size_t size, Loader&& load) {
    const InputFile input(data, size);
    offnet::StateDict state;
    try {
        state = load(input.path(), shapes_only_check());
    } catch (const offnet::Error&) {
        return 0;
    }
    check_state_dict(state);
    return 0;
}

// Every value a calib reader returned is finite.
template <size_t N>
void check_finite(const std::array<double, N>& values) {
    for (double v : values) FUZZ_CHECK(std::isfinite(v));
}

}  // namespace offnet_fuzz
