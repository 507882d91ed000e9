// Feeds a LiDAR scan to offnet::read_lidar_bin (reference/io/lidar.cpp) as both record layouts the
// pipeline reads: KITTI (4 floats per point) and ORFD (5). Findings: crashes, sanitizer reports,
// allocations beyond -rss_limit_mb, any exception other than offnet::Error, and a successful read
// with a non-finite coordinate or points unaccounted for.
#include <cmath>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    const std::string& path = input.path();
    for (int floats_per_point : {4, 5}) {
        offnet::PointCloud cloud;
        try {
            cloud = offnet::read_lidar_bin(path, floats_per_point);
        } catch (const offnet::Error&) {
            continue;
        }
        FUZZ_CHECK(cloud.xyz.size() % 3 == 0 && cloud.size() > 0);
        FUZZ_CHECK(cloud.size() + cloud.dropped_nonfinite == size / (4u * floats_per_point));
        for (float v : cloud.xyz) FUZZ_CHECK(std::isfinite(v));
    }
    return 0;
}
