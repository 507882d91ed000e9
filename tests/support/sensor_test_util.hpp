// Helpers shared by the sensor tests: data paths, a scratch directory, and running the golden
// scripts with /usr/bin/python3 (tests skip when it lacks torch / scipy / cv2).
#pragma once
#include <cstdlib>
#include <string>
#include "support/golden_skip.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <stdexcept>
#include "core/tensor_check.hpp"
#include "offnet/tensor.hpp"

#ifndef OFFNET_SOURCE_DIR
#define OFFNET_SOURCE_DIR "."
#endif

namespace offnet_test {

inline std::string source_path(const std::string& rel) { return std::string(OFFNET_SOURCE_DIR) + "/" + rel; }
inline std::string data_path(const std::string& rel) { return source_path("data/" + rel); }

// A fresh directory under $TMPDIR (or /tmp), one per test process.
inline const std::string& scratch_dir() {
    static const std::string dir = [] {
        const char* t = std::getenv("TMPDIR");
        std::string templ = std::string(t && *t ? t : "/tmp") + "/offnet_sensor_XXXXXX";
        char* made = mkdtemp(templ.data());
        if (!made) throw std::runtime_error("cannot create a scratch directory");
        return std::string(made);
    }();
    return dir;
}
inline std::string scratch(const std::string& name) { return scratch_dir() + "/" + name; }

#ifdef OFFNET_PYTHON
constexpr const char* kPython = OFFNET_PYTHON;  // the lead's CMake defines it
#else
constexpr const char* kPython = "/usr/bin/python3";
#endif

// True if /usr/bin/python3 can import every module in `modules` (space separated).
inline bool python_has(const std::string& modules) {
    std::string imports;
    for (size_t b = 0; b < modules.size();) {
        size_t e = modules.find(' ', b);
        if (e == std::string::npos) e = modules.size();
        if (e > b) imports += "import " + modules.substr(b, e - b) + ";";
        b = e + 1;
    }
    const std::string cmd = std::string(kPython) + " -c '" + imports + "' >/dev/null 2>&1";
    return std::system(cmd.c_str()) == 0;
}

// Runs scripts/golden/<script> (the reference scripts that make golden data) with arguments;
// true on exit status 0.
inline bool run_script(const std::string& script, const std::string& args) {
    const std::string cmd = std::string(kPython) + " " + source_path("scripts/golden/" + script) + " " + args;
    return std::system(cmd.c_str()) == 0;
}

// A 61 x 83 depth map quantized like a PNG (x/256 m) with 15% holes (0) and 30% ties with the
// left neighbour: the inf/NaN and zero-denominator cases of SNE, plus the image border.
inline offnet::Tensor depth_with_holes_and_ties() {
    std::mt19937 rng(11);
    std::uniform_int_distribution<int> q(0, 2000);
    std::bernoulli_distribution hole(0.15), tie(0.3);
    offnet::Tensor z({61, 83});
    for (size_t i = 0; i < z.data.size(); ++i) {
        if (hole(rng))
            z.data[i] = 0;
        else if (i > 0 && tie(rng))
            z.data[i] = z.data[i - 1];
        else
            z.data[i] = static_cast<float>(q(rng)) / 256.0f;
    }
    return z;
}

// Per-pixel comparison of two 3 x H x W normal maps: pixels within `tol` (max over channels),
// the largest difference, and pixels where exactly one side is the (0, 0, -1) fallback.
struct NormalsDiff {
    size_t pixels = 0, within = 0, fallback_mismatch = 0;
    double max_abs = 0;
};

inline NormalsDiff compare_normals(const offnet::Tensor& a, const offnet::Tensor& b, float tol) {
    // The shape rule of the one comparison (core/tensor_check.hpp); 3 planes.
    if (!offnet::check::same_shape(a, b) || a.data.size() % 3 != 0)
        throw std::runtime_error("compare_normals: normals " + a.shape_str() + " and " + b.shape_str() +
                                 " are not the same 3 x H x W map");
    NormalsDiff d;
    const size_t plane = a.data.size() / 3;
    d.pixels = plane;
    auto is_fallback = [](const offnet::Tensor& t, size_t p, size_t pl) {
        return t.data[p] == 0.0f && t.data[pl + p] == 0.0f && t.data[2 * pl + p] == -1.0f;
    };
    for (size_t p = 0; p < plane; ++p) {
        double m = 0;
        for (int c = 0; c < 3; ++c) m = std::max(m, (double)std::fabs(a.data[c * plane + p] - b.data[c * plane + p]));
        d.max_abs = std::max(d.max_abs, m);
        if (m <= tol) ++d.within;
        if (is_fallback(a, p, plane) != is_fallback(b, p, plane)) ++d.fallback_mismatch;
    }
    return d;
}

}  // namespace offnet_test
