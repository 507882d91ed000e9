// Camera calibration in the ROS camera_info YAML layout (what camera_calibration writes and
// camera_info_manager reads) plus the LiDAR-to-camera transform, read with yaml-cpp. yaml-cpp
// parses recursively, so the text is checked first for nesting no calibration file needs (a
// hostile file nested thousands deep would overflow the stack).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"
#include "reference/io/rigid_transform.hpp"

namespace offnet {
namespace {

constexpr size_t kMaxYamlBytes = 1 << 20;
constexpr int kMaxNesting = 16;

// Bracket depth outside quotes and comments, and indentation, both bounded; anchors and aliases
// refused (a calibration has no use for them, and aliases are how YAML bombs are built).
void check_yaml_shape(const std::string& text, const std::string& where) {
    int depth = 0;
    bool in_single = false, in_double = false;
    size_t column = 0;
    bool line_start = true, comment = false;
    for (size_t i = 0; i < text.size(); ++i) {
        const char c = text[i];
        if (c == '\n') {
            column = 0;
            line_start = true;
            comment = false;
            in_single = in_double = false;  // plain scalars in this layout never span lines
            continue;
        }
        if (line_start && c == ' ') {
            require(++column <= 64, where + ": indented more than 64 columns (nested deeper than a calibration is)");
            continue;
        }
        line_start = false;
        if (comment) continue;
        if (in_double) {
            if (c == '\\')
                ++i;
            else if (c == '"')
                in_double = false;
            continue;
        }
        if (in_single) {
            if (c == '\'') in_single = false;
            continue;
        }
        if (c == '#')
            comment = true;
        else if (c == '"')
            in_double = true;
        else if (c == '\'')
            in_single = true;
        else if (c == '[' || c == '{')
            require(++depth <= kMaxNesting, where + ": brackets nested deeper than 16");
        else if (c == ']' || c == '}')
            --depth;
        else if ((c == '&' || c == '*') && (i == 0 || text[i - 1] == ' ' || text[i - 1] == ':' || text[i - 1] == '['))
            throw Error(where + ": YAML anchors and aliases (& and *) are not accepted in a calibration file");
    }
}

// A key twice in one mapping: yaml-cpp keeps both and answers with one, so which the writer meant
// is unknown. Refused at every level.
void require_unique_keys(const YAML::Node& node, const std::string& where, int depth = 0) {
    require(depth <= kMaxNesting, where + ": nested deeper than 16");
    if (node.IsMap()) {
        std::set<std::string> keys;
        for (const auto& kv : node) {
            const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "(a non-scalar key)";
            require(keys.insert(key).second, where + ": key '" + printable(key) + "' appears twice");
            require_unique_keys(kv.second, where, depth + 1);
        }
    } else if (node.IsSequence()) {
        for (const auto& item : node) require_unique_keys(item, where, depth + 1);
    }
}

// `rows` x `cols` numbers of a {rows, cols, data} block (camera_info's layout), or a plain list
// of rows*cols numbers, or a list of `rows` lists.
std::vector<double> matrix(const YAML::Node& root, const char* key, int rows, int cols, const std::string& where) {
    const size_t numbers = static_cast<size_t>(rows) * static_cast<size_t>(cols);
    const YAML::Node node = root[key];
    require(node.IsDefined() && !node.IsNull(), where + ": no '" + key + "'");
    const std::string what = where + ": '" + std::string(key) + "'";
    YAML::Node data = node;
    if (node.IsMap()) {
        require(node["rows"].IsDefined() && node["cols"].IsDefined() && node["data"].IsDefined(),
                what + " must have rows, cols and data");
        require(node["rows"].as<int>() == rows && node["cols"].as<int>() == cols,
                what + " is " + node["rows"].as<std::string>() + "x" + node["cols"].as<std::string>() + ", expected " +
                    std::to_string(rows) + "x" + std::to_string(cols));
        data = node["data"];
    }
    require(data.IsSequence(), what + " must be a list of numbers");
    std::vector<double> out;
    size_t nested_rows = 0;
    bool saw_number = false;
    for (const auto& item : data) {
        if (item.IsSequence()) {
            require(!saw_number, what + " mixes single numbers and rows (lists)");
            // A list of rows: each exactly `cols` long (a ragged row shifts every later number).
            require(item.size() == static_cast<size_t>(cols), what + ": row " + std::to_string(nested_rows) + " has " +
                                                                  std::to_string(item.size()) + " numbers, expected " +
                                                                  std::to_string(cols));
            ++nested_rows;
            for (const auto& v : item) out.push_back(v.as<double>());
        } else {
            require(nested_rows == 0, what + " mixes rows (lists) and single numbers");
            saw_number = true;
            out.push_back(item.as<double>());
        }
        require(out.size() <= numbers, what + " has more than " + std::to_string(numbers) + " numbers");
    }
    require(out.size() == numbers,
            what + " has " + std::to_string(out.size()) + " numbers, expected " + std::to_string(numbers));
    for (double v : out) require(std::isfinite(v), what + " holds a non-finite number");
    return out;
}

}  // namespace

bool is_camera_yaml(const std::string& path) {
    std::string tail = path.substr(path.find_last_of('.') == std::string::npos ? path.size() : path.find_last_of('.'));
    std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char c) { return std::tolower(c); });
    return tail == ".yaml" || tail == ".yml";
}

CameraIntrinsics CameraYaml::intrinsics() const {
    return {static_cast<float>(P[0]), static_cast<float>(P[5]), static_cast<float>(P[2]), static_cast<float>(P[6])};
}

CameraYaml read_camera_yaml(const std::string& path) {
    const std::string where = "camera YAML " + path;
    const uint64_t bytes = require_input_file(path, "camera YAML");
    require(bytes <= kMaxYamlBytes, where + ": " + std::to_string(bytes) + " bytes; a calibration is under 1 MiB");
    std::ifstream in(path, std::ios::binary);
    std::stringstream s;
    s << in.rdbuf();
    const std::string text = s.str();
    check_yaml_shape(text, where);
    CameraYaml cam;
    try {
        const YAML::Node root = YAML::Load(text);
        require(root.IsMap(), where + ": expected a mapping (image_width, camera_matrix, ...)");
        require_unique_keys(root, where);
        require(root["image_width"].IsDefined() && root["image_height"].IsDefined(),
                where + ": no image_width / image_height");
        cam.width = root["image_width"].as<int>();
        cam.height = root["image_height"].as<int>();
        require(cam.width > 0 && cam.height > 0 && cam.width <= 16384 && cam.height <= 16384,
                where + ": image size " + std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                    " (expected 1..16384 on a side)");
        if (root["projection_matrix"].IsDefined()) {
            // ROS: the rectified image's camera (image_rect); distortion already removed.
            const std::vector<double> p = matrix(root, "projection_matrix", 3, 4, where);
            std::copy(p.begin(), p.end(), cam.P.begin());
            cam.source = "projection_matrix";
        } else {
            const std::vector<double> k = matrix(root, "camera_matrix", 3, 3, where);
            if (root["distortion_coefficients"].IsDefined()) {
                const YAML::Node d = root["distortion_coefficients"];
                const YAML::Node data = d.IsMap() ? d["data"] : d;
                require(data.IsSequence(), where + ": 'distortion_coefficients' must hold a list of numbers");
                for (const auto& v : data)
                    require(v.as<double>() == 0.0,
                            where + ": non-zero distortion_coefficients and no projection_matrix: the pipeline "
                                    "projects with a pinhole camera (give the rectified image and its "
                                    "projection_matrix)");
            }
            for (size_t r = 0; r < 3; ++r)
                for (size_t c = 0; c < 3; ++c) cam.P[r * 4 + c] = k[r * 3 + c];
            cam.source = "camera_matrix";
        }
        require(cam.P[0] > 0 && cam.P[5] > 0, where + ": the focal lengths (fx, fy) must be positive");
        require(cam.P[8] == 0 && cam.P[9] == 0 && cam.P[10] == 1,
                where + ": the camera matrix's last row must be [0, 0, 1] (a pinhole camera)");
        const YAML::Node t = root["lidar_to_camera"];
        require(t.IsDefined(), where + ": no 'lidar_to_camera' (the 4x4 transform of LiDAR points into the camera "
                                       "frame, x right, y down, z forward)");
        const bool is_34 = t.IsMap() && t["rows"].IsDefined() && t["rows"].as<int>() == 3;
        const std::vector<double> m = matrix(root, "lidar_to_camera", is_34 ? 3 : 4, 4, where);
        std::copy(m.begin(), m.end(), cam.lidar_to_camera.begin());
        if (is_34) {
            cam.lidar_to_camera[12] = cam.lidar_to_camera[13] = cam.lidar_to_camera[14] = 0;
            cam.lidar_to_camera[15] = 1;
        }
        require(cam.lidar_to_camera[12] == 0 && cam.lidar_to_camera[13] == 0 && cam.lidar_to_camera[14] == 0 &&
                    cam.lidar_to_camera[15] == 1,
                where + ": lidar_to_camera's last row must be [0, 0, 0, 1] (a rigid transform)");
        require_rotation(cam.lidar_to_camera.data(), 4, where + ": lidar_to_camera's rotation (its upper-left 3x3)");
    } catch (const YAML::Exception& e) {
        throw Error(where + ": " + e.what());
    }
    return cam;
}

}  // namespace offnet
