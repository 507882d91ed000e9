// Helpers shared by the evaluation and geometric tests: error expectations, a per-binary-dir
// synthetic ORFD dataset made with scripts/golden/make_synthetic_orfd.py, and tiny image builders.
#pragma once
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <string>

#include <gtest/gtest.h>

#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"
#include "support/sensor_test_util.hpp"

namespace offnet_test {

#ifndef OFFNET_BINARY_DIR
#define OFFNET_BINARY_DIR "."
#endif

// Expects fn to throw offnet::Error whose message contains every needle.
template <class F>
void expect_error(F fn, std::initializer_list<std::string> needles) {
    try {
        fn();
        ADD_FAILURE() << "expected offnet::Error";
    } catch (const offnet::Error& e) {
        for (const auto& n : needles)
            EXPECT_NE(std::string(e.what()).find(n), std::string::npos)
                << "message '" << e.what() << "' lacks '" << n << "'";
    }
}

// Generates (fresh each call) a synthetic dataset under OFFNET_BINARY_DIR/eval_synth/<name>.
// Returns "" when python3 with numpy + cv2 is not available (the caller skips).
inline std::string make_synthetic(const std::string& name, const std::string& args) {
    if (!python_has("numpy cv2")) return "";
    const std::string dir = std::string(OFFNET_BINARY_DIR) + "/eval_synth/" + name;
    std::filesystem::remove_all(dir);
    if (!run_script("make_synthetic_orfd.py", "--out " + dir + " " + args)) return "";
    return dir;
}

// W x H RGB image filled with one colour.
inline offnet::ImageU8 solid_rgb(int w, int h, uint8_t r, uint8_t g, uint8_t b) {
    offnet::ImageU8 im;
    im.width = w;
    im.height = h;
    im.channels = 3;
    im.data.resize(static_cast<size_t>(w) * h * 3);
    for (size_t i = 0; i < static_cast<size_t>(w) * h; ++i) {
        im.data[3 * i] = r;
        im.data[3 * i + 1] = g;
        im.data[3 * i + 2] = b;
    }
    return im;
}

}  // namespace offnet_test
