// Calibration readers for ORFD (cam_K, cam_RT, lidar_R, lidar_T) and KITTI (P2, R0_rect,
// Tr_velo_to_cam). Both formats are `key: floats` lines, so one parser serves both.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"
#include "reference/io/rigid_transform.hpp"

namespace offnet {
namespace {

// key -> raw text after the colon. Values are parsed only for the keys asked for, so an unknown
// key with non-numeric content (some KITTI variants have such lines) cannot break a read.
std::map<std::string, std::string> read_key_lines(const std::string& path) {
    require_input_file(path, "calib file");
    std::ifstream in(path);
    require(static_cast<bool>(in), "calib file " + path + ": cannot open");
    std::map<std::string, std::string> lines;
    std::string line;
    size_t line_number = 0;
    while (std::getline(in, line)) {
        ++line_number;
        if (line_number == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // a UTF-8 byte order mark
        // A calib is text; a byte outside printable ASCII (a binary file, say) would otherwise
        // reach a message raw, as a key.
        for (const char ch : line) {
            const auto b = static_cast<unsigned char>(ch);
            require(b == '\t' || b == '\r' || (b >= 0x20 && b < 0x7f),
                    "calib file " + path + ": line " + std::to_string(line_number) + " holds byte " +
                        printable(std::string(1, ch)) + ", not text (expected 'key: numbers' lines)");
        }
        const size_t colon = line.find(':');
        if (colon == std::string::npos) continue;  // blank or foreign line
        std::string key = line.substr(0, colon);
        const size_t b = key.find_first_not_of(" \t\r");
        const size_t e = key.find_last_not_of(" \t\r");
        if (b == std::string::npos) continue;
        key = key.substr(b, e - b + 1);
        // Two values for one key: which one the writer meant cannot be known.
        require(lines.emplace(key, line.substr(colon + 1)).second,
                "calib file " + path + ": key '" + key + "' appears twice");
    }
    return lines;
}

// The other format's keys, when a file has them: a calib given without the right format gets a
// hint instead of a bare "missing key".
std::string other_format_hint(const std::map<std::string, std::string>& lines, const std::string& missing) {
    const bool kitti_keys = lines.count("P2") && lines.count("Tr_velo_to_cam");
    const bool orfd_keys = lines.count("cam_K") && lines.count("lidar_R");
    if ((missing == "cam_K" || missing == "cam_RT" || missing == "lidar_R" || missing == "lidar_T") && kitti_keys)
        return "; it has KITTI's keys (P2, Tr_velo_to_cam): read it as the KITTI format (--format kitti)";
    if ((missing == "P2" || missing == "R0_rect" || missing == "Tr_velo_to_cam") && orfd_keys)
        return "; it has ORFD's keys (cam_K, lidar_R): read it as the ORFD format (--format orfd, the default)";
    return "";
}

template <size_t N>
std::array<double, N> parse_key(const std::map<std::string, std::string>& lines, const std::string& key,
                                const std::string& path) {
    auto it = lines.find(key);
    require(it != lines.end(), "calib file " + path + ": missing key '" + key + "' (expected " + std::to_string(N) +
                                   " floats)" + other_format_hint(lines, key));
    std::istringstream ss(it->second);
    std::vector<double> values;
    std::string token;
    while (ss >> token) {
        errno = 0;
        char* end = nullptr;
        const double v = std::strtod(token.c_str(), &end);
        require(end != token.c_str() && *end == '\0' && errno != ERANGE && std::isfinite(v),
                "calib file " + path + ": key '" + key + "' has a non-numeric value '" + token + "'");
        values.push_back(v);
    }
    require(values.size() == N, "calib file " + path + ": key '" + key + "' has " + std::to_string(values.size()) +
                                    " floats, expected " + std::to_string(N));
    std::array<double, N> out{};
    for (size_t i = 0; i < N; ++i) out[i] = values[i];
    return out;
}

}  // namespace

OrfdCalib read_orfd_calib(const std::string& path) {
    const auto lines = read_key_lines(path);
    OrfdCalib c;
    c.K = parse_key<9>(lines, "cam_K", path);
    c.RT = parse_key<16>(lines, "cam_RT", path);
    c.lidar_R = parse_key<9>(lines, "lidar_R", path);
    c.lidar_T = parse_key<3>(lines, "lidar_T", path);
    require(c.K[0] > 0 && c.K[4] > 0, "calib file " + path + ": cam_K must have fx, fy > 0");
    require_rotation(c.RT.data(), 4, "calib file " + path + ": cam_RT's rotation (its upper-left 3x3)");
    require(c.RT[12] == 0 && c.RT[13] == 0 && c.RT[14] == 0 && c.RT[15] == 1,
            "calib file " + path + ": cam_RT's last row must be 0 0 0 1 (a rigid transform), got " +
                std::to_string(c.RT[12]) + " " + std::to_string(c.RT[13]) + " " + std::to_string(c.RT[14]) + " " +
                std::to_string(c.RT[15]));
    require_rotation(c.lidar_R.data(), 3, "calib file " + path + ": lidar_R");
    return c;
}

KittiCalib read_kitti_calib(const std::string& path) {
    const auto lines = read_key_lines(path);
    KittiCalib c;
    c.P2 = parse_key<12>(lines, "P2", path);
    c.R0_rect = parse_key<9>(lines, "R0_rect", path);
    c.Tr_velo_to_cam = parse_key<12>(lines, "Tr_velo_to_cam", path);
    require(c.P2[0] > 0 && c.P2[5] > 0, "calib file " + path + ": P2 must have fx, fy > 0");
    require_rotation(c.R0_rect.data(), 3, "calib file " + path + ": R0_rect");
    require_rotation(c.Tr_velo_to_cam.data(), 4, "calib file " + path + ": Tr_velo_to_cam's rotation (its left 3x3)");
    return c;
}

CameraIntrinsics OrfdCalib::intrinsics() const {
    return {static_cast<float>(K[0]), static_cast<float>(K[4]), static_cast<float>(K[2]), static_cast<float>(K[5])};
}

CameraIntrinsics KittiCalib::intrinsics() const {
    return {static_cast<float>(P2[0]), static_cast<float>(P2[5]), static_cast<float>(P2[2]), static_cast<float>(P2[6])};
}

}  // namespace offnet
