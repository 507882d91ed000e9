// Feeds an ORFD calib/<ts>.txt to offnet::read_orfd_calib (reference/io/calib.cpp). Findings: crashes,
// sanitizer reports, allocations beyond -rss_limit_mb, any exception other than offnet::Error, and
// a successful read with a non-finite value or fx, fy <= 0.
#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    const std::string& path = input.path();
    offnet::OrfdCalib calib;
    try {
        calib = offnet::read_orfd_calib(path);
    } catch (const offnet::Error&) {
        return 0;
    }
    offnet_fuzz::check_finite(calib.K);
    offnet_fuzz::check_finite(calib.RT);
    offnet_fuzz::check_finite(calib.lidar_R);
    offnet_fuzz::check_finite(calib.lidar_T);
    const offnet::CameraIntrinsics in = calib.intrinsics();
    FUZZ_CHECK(in.fx > 0 && in.fy > 0);
    return 0;
}
