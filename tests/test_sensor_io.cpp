// Readers and writers of sensor data: values on the bundled data and every error case.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"
#include "support/sensor_test_util.hpp"

using namespace offnet;
using offnet_test::data_path;
using offnet_test::scratch;

namespace {

const char* kOrfdTs = "1623721491895";
std::string orfd(const std::string& dir, const std::string& ext) {
    return data_path(std::string("orfd-examples/y0613_1242/") + dir + "/" + kOrfdTs + ext);
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

void write_floats(const std::string& path, const std::vector<float>& v, size_t extra_bytes = 0) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(v.size() * 4));
    for (size_t i = 0; i < extra_bytes; ++i) out.put('\0');
}

// Expects fn to throw offnet::Error whose message contains every needle.
template <class F>
void expect_error(F fn, std::initializer_list<std::string> needles) {
    try {
        fn();
        ADD_FAILURE() << "expected offnet::Error";
    } catch (const Error& e) {
        for (const auto& n : needles)
            EXPECT_NE(std::string(e.what()).find(n), std::string::npos)
                << "message '" << e.what() << "' lacks '" << n << "'";
    }
}

}  // namespace

TEST(OrfdCalib, ReadsBundledFile) {
    const OrfdCalib c = read_orfd_calib(orfd("calib", ".txt"));
    EXPECT_DOUBLE_EQ(c.K[0], 1487.752825);
    EXPECT_DOUBLE_EQ(c.K[5], 376.483801);
    EXPECT_DOUBLE_EQ(c.RT[3], 0.0019129833672195673);
    EXPECT_DOUBLE_EQ(c.RT[15], 1.0);
    EXPECT_DOUBLE_EQ(c.lidar_R[0], -0.996479);
    EXPECT_DOUBLE_EQ(c.lidar_T[2], 0.0);
    const CameraIntrinsics k = c.intrinsics();
    EXPECT_FLOAT_EQ(k.fx, 1487.752825f);
    EXPECT_FLOAT_EQ(k.fy, 1471.063437f);
    EXPECT_FLOAT_EQ(k.cx, 625.011716f);
    EXPECT_FLOAT_EQ(k.cy, 376.483801f);  // no -8 here: that is SNE's option
}

TEST(OrfdCalib, ErrorsNameKeyAndFile) {
    const std::string base = "cam_K: 1 0 0 0 1 0 0 0 1\ncam_RT: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"
                             "lidar_R: 1 0 0 0 1 0 0 0 1\n";
    const std::string missing = scratch("orfd_missing.txt");
    write_text(missing, base + "other_key: 1 2\n");
    expect_error([&] { read_orfd_calib(missing); }, {"lidar_T", missing});
    const std::string short_t = scratch("orfd_short.txt");
    write_text(short_t, base + "lidar_T: 0 0\n");
    expect_error([&] { read_orfd_calib(short_t); }, {"lidar_T", "2 floats", "expected 3", short_t});
    const std::string junk = scratch("orfd_junk.txt");
    write_text(junk, base + "lidar_T: 0 x 0\n");
    expect_error([&] { read_orfd_calib(junk); }, {"lidar_T", "'x'"});
    const std::string ok = scratch("orfd_ok.txt");
    write_text(ok, "\n# comment line without key ignored\nunknown: a b c\n" + base + "lidar_T: 1 2 3");
    EXPECT_DOUBLE_EQ(read_orfd_calib(ok).lidar_T[2], 3.0);
    expect_error([&] { read_orfd_calib(scratch("does_not_exist.txt")); }, {"does_not_exist.txt", "no such file"});
}

// A scaled, sheared, mirrored or projective "rigid transform" would put every LiDAR point in the
// wrong place with no other sign: each reader refuses it, naming the key.
TEST(Calib, RotationsMustBeRotations) {
    const std::string k = "cam_K: 1 0 0 0 1 0 0 0 1\n", rt = "cam_RT: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n",
                      lr = "lidar_R: 1 0 0 0 1 0 0 0 1\n", lt = "lidar_T: 0 0 0\n";
    const std::string orfd = scratch("orfd_rigid.txt");
    write_text(orfd, k + "cam_RT: 1000 0 0 0 0 1000 0 0 0 0 1000 0 0 0 0 1\n" + lr + lt);
    expect_error([&] { read_orfd_calib(orfd); }, {orfd, "cam_RT", "not orthonormal"});
    write_text(orfd, k + "cam_RT: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0.5 1\n" + lr + lt);
    expect_error([&] { read_orfd_calib(orfd); }, {"cam_RT", "last row", "0 0 0 1"});
    write_text(orfd, k + rt + "lidar_R: 1000 0 0 0 1000 0 0 0 1000\n" + lt);
    expect_error([&] { read_orfd_calib(orfd); }, {"lidar_R", "not orthonormal"});
    write_text(orfd, k + rt + "lidar_R: 1 0.5 0 0 1 0 0 0 1\n" + lt);  // a shear
    expect_error([&] { read_orfd_calib(orfd); }, {"lidar_R", "not orthonormal"});
    write_text(orfd, k + rt + "lidar_R: -1 0 0 0 1 0 0 0 1\n" + lt);
    expect_error([&] { read_orfd_calib(orfd); }, {"lidar_R", "determinant", "mirror"});
    const std::string p2 = "P2: 1 0 0 0 0 1 0 0 0 0 1 0\n", r0 = "R0_rect: 1 0 0 0 1 0 0 0 1\n";
    const std::string kitti = scratch("kitti_rigid.txt");
    write_text(kitti, p2 + "R0_rect: 1000 0 0 0 1000 0 0 0 1000\n" + "Tr_velo_to_cam: 1 0 0 0 0 1 0 0 0 0 1 0\n");
    expect_error([&] { read_kitti_calib(kitti); }, {kitti, "R0_rect", "not orthonormal"});
    write_text(kitti, p2 + r0 + "Tr_velo_to_cam: 0 -1 0 0 0 0 -1 0 -1 0 0 0\n");
    expect_error([&] { read_kitti_calib(kitti); }, {"Tr_velo_to_cam", "determinant"});
    // A translation is not checked, and a real rotation (printed to six decimals) passes.
    write_text(kitti, p2 + r0 + "Tr_velo_to_cam: 0 -1 0 5 0 0 -1 -80 1 0 0 0.3\n");
    EXPECT_DOUBLE_EQ(read_kitti_calib(kitti).Tr_velo_to_cam[3], 5.0);
    EXPECT_DOUBLE_EQ(read_orfd_calib(data_path("orfd-examples/y0613_1242/calib/1623721491895.txt")).lidar_R[0],
                     -0.996479);
}

TEST(KittiCalib, ReadsObjectAndRoadFiles) {
    const KittiCalib c = read_kitti_calib(data_path("kitti-object/training/calib/000000.txt"));
    EXPECT_DOUBLE_EQ(c.P2[0], 707.0493);
    EXPECT_DOUBLE_EQ(c.P2[3], 45.75831);
    EXPECT_DOUBLE_EQ(c.R0_rect[8], 0.9999556);
    EXPECT_DOUBLE_EQ(c.Tr_velo_to_cam[11], -0.3321029);
    EXPECT_FLOAT_EQ(c.intrinsics().cy, 180.5066f);
    const KittiCalib road = read_kitti_calib(data_path("kitti-road-sne/calib.txt"));
    const CameraIntrinsics k = road.intrinsics();
    EXPECT_FLOAT_EQ(k.fx, 721.5377f);
    EXPECT_FLOAT_EQ(k.fy, 721.5377f);
    EXPECT_FLOAT_EQ(k.cx, 609.5593f);
    EXPECT_FLOAT_EQ(k.cy, 172.854f);
    const std::string bad = scratch("kitti_bad.txt");
    write_text(bad, "P2: 1 0 0 0 0 1 0 0 0 0 1 0\nR0_rect: 1 0 0 0 1 0 0 0 1\n");
    expect_error([&] { read_kitti_calib(bad); }, {"Tr_velo_to_cam", bad});
}

TEST(LidarScan, ReadsKittiScan) {
    const std::string path = data_path("kitti-object/training/velodyne/000000.bin");
    const PointCloud pc = read_lidar_bin(path, 4);
    EXPECT_EQ(pc.size(), 1846144u / 16u);
    EXPECT_EQ(pc.dropped_nonfinite, 0u);
    std::ifstream in(path, std::ios::binary);
    float first[4];
    in.read(reinterpret_cast<char*>(first), 16);
    EXPECT_EQ(pc.xyz[0], first[0]);
    EXPECT_EQ(pc.xyz[2], first[2]);
}

TEST(LidarScan, ErrorCases) {
    expect_error([] { read_lidar_bin(scratch("nope.bin"), 4); }, {"nope.bin", "no such file"});
    const std::string truncated = scratch("truncated.bin");
    write_floats(truncated, std::vector<float>(10, 1.0f), 2);  // 42 bytes
    expect_error([&] { read_lidar_bin(truncated, 5); }, {truncated, "42 bytes", "multiple of 20"});
    const std::string empty = scratch("empty.bin");
    write_floats(empty, {});
    expect_error([&] { read_lidar_bin(empty, 4); }, {empty, "empty"});
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = INFINITY;
    const std::string some_nan = scratch("some_nan.bin");
    write_floats(some_nan, {1, 2, 3, 0, 0, nan, 1, 2, 0, 0, 4, 5, 6, 0, 0, 7, inf, 8, 0, 0});
    const PointCloud pc = read_lidar_bin(some_nan, 5);
    EXPECT_EQ(pc.size(), 2u);
    EXPECT_EQ(pc.dropped_nonfinite, 2u);
    EXPECT_EQ(pc.xyz, (std::vector<float>{1, 2, 3, 4, 5, 6}));
    const std::string all_nan = scratch("all_nan.bin");
    write_floats(all_nan, {nan, 0, 0, 0, 0, nan, 0, 0});
    expect_error([&] { read_lidar_bin(all_nan, 4); }, {all_nan, "NaN"});
    expect_error([&] { read_lidar_bin(some_nan, 2); }, {"floats_per_point"});
}

TEST(Images, ReadRgbConvertsBgrToRgb) {
    const std::string path = orfd("image_data", ".png");
    const ImageU8 img = read_rgb(path);
    ASSERT_EQ(img.width, 1280);
    ASSERT_EQ(img.height, 720);
    ASSERT_EQ(img.channels, 3);
    const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
    for (int p : {0, 12345, 1280 * 720 - 1}) {
        const cv::Vec3b px = bgr.at<cv::Vec3b>(p / 1280, p % 1280);
        EXPECT_EQ(img.data[3 * p + 0], px[2]);
        EXPECT_EQ(img.data[3 * p + 1], px[1]);
        EXPECT_EQ(img.data[3 * p + 2], px[0]);
    }
}

TEST(Images, ReadRgbRejectsDepthAndGray) {
    expect_error([] { read_rgb(orfd("dense_depth", ".png")); }, {"16-bit", "dense_depth"});
    const std::string gray = scratch("gray.png");
    cv::imwrite(gray, cv::Mat(4, 5, CV_8UC1, cv::Scalar(7)));
    expect_error([&] { read_rgb(gray); }, {gray, "1"});
    const std::string garbage = scratch("garbage.png");
    write_text(garbage, "not an image");
    expect_error([&] { read_rgb(garbage); }, {garbage, "decode"});
    expect_error([] { read_rgb(scratch("missing.png")); }, {"missing.png", "no such file"});
}

TEST(Images, DepthPngReadWrite) {
    const std::string path = orfd("dense_depth", ".png");
    const Tensor d = read_depth_png(path, 256.0f);
    ASSERT_EQ(d.shape, (std::vector<int64_t>{720, 1280}));
    const cv::Mat raw = cv::imread(path, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(d.data[720 * 1280 - 1], raw.at<uint16_t>(719, 1279) / 256.0f);
    // Round trip is exact for depth*256 values.
    const std::string out = scratch("depth_rt.png");
    write_depth_png(out, d, 256.0f);
    const Tensor back = read_depth_png(out, 256.0f);
    EXPECT_EQ(back.data, d.data);
    // Rounding, clamping, NaN and negatives.
    const Tensor odd({1, 5}, {1.0f / 512, 300.0f, -1.0f, std::numeric_limits<float>::quiet_NaN(), 3.0f / 512});
    write_depth_png(out, odd, 256.0f);
    const cv::Mat m = cv::imread(out, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(m.type(), CV_16UC1);
    EXPECT_EQ(m.at<uint16_t>(0, 0), 0);      // 0.5 rounds half to even
    EXPECT_EQ(m.at<uint16_t>(0, 1), 65535);  // clamped
    EXPECT_EQ(m.at<uint16_t>(0, 2), 0);
    EXPECT_EQ(m.at<uint16_t>(0, 3), 0);
    EXPECT_EQ(m.at<uint16_t>(0, 4), 2);  // 1.5 rounds half to even
    // An 8-bit PNG is refused.
    const std::string eight = scratch("eight.png");
    cv::imwrite(eight, cv::Mat(3, 3, CV_8UC1, cv::Scalar(1)));
    expect_error([&] { read_depth_png(eight, 256.0f); }, {eight, "16-bit", "8-bit"});
    expect_error([&] { read_depth_png(orfd("image_data", ".png"), 256.0f); }, {"1 channel"});
    expect_error([&] { write_depth_png(scratch("no_dir/x.png"), d, 256.0f); }, {"no_dir/x.png"});
}
