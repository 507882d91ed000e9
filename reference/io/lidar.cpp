// LiDAR scan reader: raw float32 records (x, y, z, then sensor-specific extras).
#include <cmath>
#include <cstring>
#include <fstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"

namespace offnet {

PointCloud read_lidar_bin(const std::string& path, int floats_per_point) {
    require(floats_per_point >= 3 && floats_per_point <= 64, "read_lidar_bin(" + path +
                                                                 "): floats_per_point must be in [3, 64], got " +
                                                                 std::to_string(floats_per_point));
    require_input_file(path, "LiDAR scan");
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    require(static_cast<bool>(in), "LiDAR scan " + path + ": cannot open");
    const std::streamoff bytes = in.tellg();
    require(bytes >= 0, "LiDAR scan " + path + ": cannot determine size");
    const size_t record = 4u * static_cast<size_t>(floats_per_point);
    require(bytes > 0, "LiDAR scan " + path + ": empty file (no points)");
    require(static_cast<size_t>(bytes) % record == 0, "LiDAR scan " + path + ": size " + std::to_string(bytes) +
                                                          " bytes is not a multiple of " + std::to_string(record) +
                                                          " (" + std::to_string(floats_per_point) +
                                                          " float32 per point); truncated or wrong format");
    std::vector<float> raw(static_cast<size_t>(bytes) / 4);
    in.seekg(0);
    in.read(reinterpret_cast<char*>(raw.data()), bytes);
    require(static_cast<bool>(in), "LiDAR scan " + path + ": read failed");
    // The files are little-endian float32 like the x86 hosts that wrote them; a big-endian host
    // would need a byte swap here (not supported).
    return point_cloud_from_records(raw.data(), raw.size() / static_cast<size_t>(floats_per_point), floats_per_point,
                                    "LiDAR scan " + path);
}

PointCloud point_cloud_from_records(const float* records, size_t count, int floats_per_point, const std::string& what) {
    require(floats_per_point >= 3 && floats_per_point <= 64,
            what + ": floats_per_point must be in [3, 64], got " + std::to_string(floats_per_point));
    require(count > 0, what + ": no points");
    PointCloud pc;
    pc.xyz.reserve(count * 3);
    for (size_t i = 0; i < count; ++i) {
        const float* p = records + i * static_cast<size_t>(floats_per_point);
        if (!(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) {
            ++pc.dropped_nonfinite;  // dropouts some drivers write as NaN
            continue;
        }
        pc.xyz.insert(pc.xyz.end(), p, p + 3);
    }
    require(pc.size() > 0,
            what + ": all " + std::to_string(count) + " points have NaN/inf coordinates (no usable point)");
    return pc;
}

}  // namespace offnet
