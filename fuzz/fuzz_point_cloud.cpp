// Feeds a file to the PCD and PLY readers (reference/io/point_cloud_files.cpp). Findings: crashes,
// sanitizer reports, allocations beyond -rss_limit_mb, any exception other than offnet::Error, and
// a successful read with a non-finite coordinate.
#include <cmath>

#include "fuzz_common.hpp"
#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const offnet_fuzz::InputFile input(data, size);
    for (auto* reader : {&offnet::read_pcd, &offnet::read_ply}) {
        offnet::PointCloud cloud;
        try {
            cloud = reader(input.path());
        } catch (const offnet::Error&) {
            continue;
        }
        FUZZ_CHECK(cloud.xyz.size() % 3 == 0 && cloud.size() > 0);
        for (float v : cloud.xyz) FUZZ_CHECK(std::isfinite(v));
    }
    return 0;
}
