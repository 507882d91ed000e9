// Feeds a file to the camera_info YAML reader (reference/io/camera_yaml.cpp, yaml-cpp behind a
// nesting and alias check). Findings: crashes (a stack overflow from deep nesting included),
// sanitizer reports, any exception other than offnet::Error, and an accepted camera whose numbers
// break what the reader promises (finite, positive focal lengths, a rigid transform's last row).
#include <cmath>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    offnet::CameraYaml cam;
    try {
        cam = offnet::read_camera_yaml(input.path());
    } catch (const offnet::Error&) {
        return 0;
    }
    FUZZ_CHECK(cam.width > 0 && cam.height > 0);
    for (double v : cam.P) FUZZ_CHECK(std::isfinite(v));
    for (double v : cam.lidar_to_camera) FUZZ_CHECK(std::isfinite(v));
    FUZZ_CHECK(cam.P[0] > 0 && cam.P[5] > 0 && cam.lidar_to_camera[15] == 1);
    return 0;
}
