// Readers and writers for the sensor inputs of the pipeline (spec sections 1 and 4): ORFD and
// KITTI calibration files, LiDAR scans, RGB images and 16-bit depth PNGs. No OpenCV or Eigen
// types in this header, so callers need neither. Every bad input is an offnet::Error naming the
// file and what was expected.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "offnet/export.hpp"
#include "offnet/tensor.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// Pinhole intrinsics as the SNE and projection code consume them (float32, like the shaders).
struct CameraIntrinsics {
    float fx = 0, fy = 0, cx = 0, cy = 0;
};

// ORFD calib/<ts>.txt: lines `key: floats`. All matrices row-major.
struct OrfdCalib {
    std::array<double, 9> K{};        // cam_K, 3x3
    std::array<double, 16> RT{};      // cam_RT, 4x4, car -> camera
    std::array<double, 9> lidar_R{};  // 3x3, LiDAR -> car
    std::array<double, 3> lidar_T{};  // 3, LiDAR -> car
    // fx = K00, fy = K11, cx = K02, cy = K12 (no "-8" here: that shift is an SNE option).
    CameraIntrinsics intrinsics() const;
};

// KITTI calib/*.txt (object or road benchmark layout): P2, R0_rect, Tr_velo_to_cam, row-major.
struct KittiCalib {
    std::array<double, 12> P2{};              // 3x4
    std::array<double, 9> R0_rect{};          // 3x3
    std::array<double, 12> Tr_velo_to_cam{};  // 3x4
    // fx = P2[0], fy = P2[5], cx = P2[2], cy = P2[6].
    CameraIntrinsics intrinsics() const;
};

// A camera in the ROS camera_info YAML layout (image_width, image_height, camera_matrix,
// distortion_coefficients, projection_matrix: {rows, cols, data}) plus a `lidar_to_camera` block
// (4x4 or 3x4, row-major, {rows, cols, data} or a list): LiDAR point -> camera frame (x right,
// y down, z forward). The camera is projection_matrix (the rectified image's, as ROS image_rect)
// when present, else camera_matrix, whose distortion must then be zero (the pipeline projects
// with a pinhole camera). Pixels follow OpenCV/ROS: (0, 0) is the centre of the top-left pixel.
struct CameraYaml {
    int width = 0, height = 0;
    std::array<double, 12> P{};                // 3x4 row-major: pixel-homogeneous from camera frame
    std::array<double, 16> lidar_to_camera{};  // 4x4 row-major
    std::string source;                        // "projection_matrix" or "camera_matrix"
    CameraIntrinsics intrinsics() const;       // fx = P[0], fy = P[5], cx = P[2], cy = P[6]
};
// Errors name the file and the key; files over 1 MiB, nested deeper than a calibration needs,
// or with YAML anchors/aliases are refused before parsing.
CameraYaml read_camera_yaml(const std::string& path);
// The path ends in .yaml or .yml (case-insensitive): a camera YAML rather than a dataset calib.
bool is_camera_yaml(const std::string& path);

// Both readers: unknown keys and blank lines are ignored; a missing key or a key with the wrong
// number of floats is an Error naming the key and the file.
OrfdCalib read_orfd_calib(const std::string& path);
KittiCalib read_kitti_calib(const std::string& path);

// A LiDAR scan reduced to x, y, z (the reflectance/ring channels are not used by the pipeline).
struct PointCloud {
    std::vector<float> xyz;        // 3 floats per point
    size_t dropped_nonfinite = 0;  // points dropped because a coordinate was NaN or inf
    size_t size() const { return xyz.size() / 3; }
};

// float32 little-endian records of floats_per_point values (5 for ORFD, 4 for KITTI), the first
// three being x, y, z. A size that is not a whole number of records, an empty file, or a scan with
// no finite point is an Error.
PointCloud read_lidar_bin(const std::string& path, int floats_per_point);
// The same from `count` records already in memory (read_lidar_bin's rule: points with a NaN/inf
// coordinate dropped and counted, none left is an Error); `what` names the source in messages.
PointCloud point_cloud_from_records(const float* records, size_t count, int floats_per_point, const std::string& what);

// Point clouds as ROS / PCL tools save them, x, y, z read (float32 or float64), other fields
// skipped; points with a NaN/inf coordinate dropped and counted as read_lidar_bin does.
//   .pcd: DATA ascii, binary or binary_compressed (LZF, fields stored one after another).
//   .ply: format ascii or binary_little_endian, x y z in the vertex element (elements before it
//         must be fixed-size in binary files).
// Headers are checked against the bytes present before anything is allocated; a malformed or
// truncated file is an Error naming it and what was expected.
PointCloud read_pcd(const std::string& path);
PointCloud read_ply(const std::string& path);
// By extension (case-insensitive): .pcd, .ply, else read_lidar_bin(path, bin_floats_per_point).
PointCloud read_point_cloud(const std::string& path, int bin_floats_per_point);

// 8-bit image, HWC, RGB order.
struct ImageU8 {
    int width = 0, height = 0, channels = 0;
    std::vector<uint8_t> data;
};

// {width, height} of an image file from its PNG/JPEG header, without decoding it (other formats
// are decoded). A missing, empty or undecodable file is an Error as in read_rgb.
std::pair<int, int> image_size(const std::string& path);
// 8-bit 3-channel (or 4-channel, alpha dropped) PNG/JPEG, converted BGR -> RGB here. A 16-bit
// or single-channel image is an Error.
ImageU8 read_rgb(const std::string& path);
// Any 8-bit picture the tool writes or reads: 1 channel (a mask, a probability picture) stays 1
// channel; 3 or 4 become RGB as read_rgb. A 16-bit image is an Error.
ImageU8 read_image_u8(const std::string& path);

// 16-bit single-channel PNG -> HxW float32 metres = value / scale_divisor (256 for ORFD, 1000 for
// the KITTI road depth). An 8-bit or multi-channel image is an Error.
Tensor read_depth_png(const std::string& path, float scale_divisor);

// HxW metres -> uint16 PNG of round(depth * scale), clamped to [0, 65535]; NaN/negative -> 0.
void write_depth_png(const std::string& path, const Tensor& hw_metres, float scale);

}  // namespace offnet
OFFNET_PUBLIC_END
