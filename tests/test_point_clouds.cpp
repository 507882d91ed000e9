// ROS-style inputs (issue 16): PCD (ascii, binary, binary_compressed) and PLY (ascii, binary)
// clouds and a camera_info YAML with lidar_to_camera, checked against the bundled KITTI scans as
// an independent writer (scripts/golden/make_point_clouds.py, NumPy and its own LZF) saves them: every
// format reads back the .bin's points exactly, `offnet depth` gives byte-identical depth PNGs from
// each, the YAML camera projects every point one pixel right and down of the published KITTI
// convention (its "- 1"), and `offnet infer --cloud --camera` runs a frame.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "support/cli_run.hpp"
#include "support/golden.hpp"

namespace fs = std::filesystem;
using namespace offnet;
using offnet::test::run_command;

using offnet::test::read_file;
using offnet::test::cli;

namespace {

const char* kFrames[] = {"000000", "000001", "000002"};
const char* kClouds[] = {"cloud_ascii.pcd", "cloud_binary.pcd", "cloud_compressed.pcd", "cloud_ascii.ply",
                         "cloud_binary.ply"};

std::string kitti(const std::string& rel) {
    return std::string(OFFNET_SOURCE_DIR) + "/data/kitti-object/training/" + rel;
}
std::string dir(const std::string& frame) { return std::string(OFFNET_BINARY_DIR) + "/point_clouds/" + frame; }

// The frame's clouds and camera YAML, written by the independent script (once per build tree).
bool make_clouds(const std::string& frame) {
    const std::string out = dir(frame);
    return offnet::test::make_folder_once(
        out, std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/golden/make_point_clouds.py --bin " +
                 kitti("velodyne/" + frame + ".bin") + " --calib " + kitti("calib/" + frame + ".txt") + " --image " +
                 kitti("image_2/" + frame + ".png") + " --out " + out + " > /dev/null");
}

}  // namespace

TEST(PointClouds, EveryFormatReadsTheScanExactly) {
    for (const char* frame : kFrames) {
        SCOPED_TRACE(frame);
        ASSERT_TRUE(make_clouds(frame));
        const PointCloud want = read_lidar_bin(kitti(std::string("velodyne/") + frame + ".bin"), 4);
        for (const char* name : kClouds) {
            SCOPED_TRACE(name);
            const PointCloud got = read_point_cloud(dir(frame) + "/" + name, 4);
            ASSERT_EQ(got.size(), want.size());
            // Exact: %.9g text and raw float32 both round-trip every float32.
            EXPECT_TRUE(got.xyz == want.xyz);
        }
    }
}

TEST(PointClouds, DepthFromEachFormatEqualsTheBinScan) {
    // One scan through the CLI (the readers above cover all three; triangulation is 0.5 s a run).
    for (const char* frame : {kFrames[0]}) {
        SCOPED_TRACE(frame);
        ASSERT_TRUE(make_clouds(frame));
        const std::string d = dir(frame), cam = d + "/camera.yaml", log = d + "/depth.log";
        ASSERT_EQ(cli("depth --format kitti --lidar " + kitti(std::string("velodyne/") + frame + ".bin") +
                          " --camera " + cam + " --sparse " + d + "/bin_sparse.png --dense " + d + "/bin_dense.png",
                      log),
                  0)
            << read_file(log);
        for (const char* name : kClouds) {
            SCOPED_TRACE(name);
            ASSERT_EQ(cli(std::string("depth --cloud ") + d + "/" + name + " --camera " + cam + " --sparse " + d +
                              "/c_sparse.png --dense " + d + "/c_dense.png",
                          log),
                      0)
                << read_file(log);
            EXPECT_TRUE(read_file(d + "/c_sparse.png") == read_file(d + "/bin_sparse.png")) << "sparse depth differs";
            EXPECT_TRUE(read_file(d + "/c_dense.png") == read_file(d + "/bin_dense.png")) << "dense depth differs";
        }
    }
}

TEST(PointClouds, CameraYamlIsTheKittiCameraWithoutItsMinusOne) {
    for (const char* frame : kFrames) {
        SCOPED_TRACE(frame);
        ASSERT_TRUE(make_clouds(frame));
        const CameraYaml cam = read_camera_yaml(dir(frame) + "/camera.yaml");
        const KittiCalib calib = read_kitti_calib(kitti(std::string("calib/") + frame + ".txt"));
        EXPECT_EQ(cam.source, "projection_matrix");
        const PointCloud cloud = read_lidar_bin(kitti(std::string("velodyne/") + frame + ".bin"), 4);
        const ProjectedPoints a = project_points(cloud, camera_projection(cam, cam.width, cam.height));
        const ProjectedPoints b = project_points(cloud, kitti_projection(calib, cam.width, cam.height));
        // By source point: the YAML pixel is the KITTI one + (1, 1); depth equal to float rounding
        // (the matrices are composed in another order). Points on the image border, and those the
        // KITTI rule x >= 0 drops, exist in one list only.
        std::map<int, size_t> in_b;
        for (size_t i = 0; i < b.size(); ++i) in_b[b.source[i]] = i;
        size_t shared = 0, shifted = 0, depth_close = 0;
        for (size_t i = 0; i < a.size(); ++i) {
            const auto it = in_b.find(a.source[i]);
            if (it == in_b.end()) continue;
            ++shared;
            shifted += a.u[i] == b.u[it->second] + 1 && a.v[i] == b.v[it->second] + 1;
            depth_close += std::abs(a.depth[i] - b.depth[it->second]) <= 1e-5f * b.depth[it->second];
        }
        ASSERT_GT(shared, 10000u);
        // su/s within float rounding of a half-integer lands either way: a handful of points.
        EXPECT_GE(shifted, shared - 10) << shifted << " of " << shared;
        EXPECT_EQ(depth_close, shared);
    }
}

TEST(PointClouds, InferRunsOnACloudAndACameraYaml) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy missing";
    ASSERT_TRUE(make_clouds("000001"));
    const std::string d = dir("000001"), out = d + "/infer", log = d + "/infer.log";
    fs::remove_all(out);
    ASSERT_EQ(cli("infer --model geometric --size 608x192 --image " + kitti("image_2/000001.png") + " --cloud " + d +
                      "/cloud_compressed.pcd --camera " + d + "/camera.yaml --out " + out,
                  log),
              0)
        << read_file(log);
    EXPECT_TRUE(fs::exists(out + "/000001_mask.png")) << read_file(log);
    EXPECT_TRUE(fs::exists(out + "/000001_overlay.png"));
    // A camera of another size than the image: refused, naming both.
    std::string yaml = read_file(d + "/camera.yaml");
    yaml.replace(yaml.find("image_width: "), 13, "image_width: 1");
    std::ofstream(d + "/wrong_size.yaml") << yaml;
    EXPECT_EQ(cli("infer --model geometric --size 608x192 --strict --image " + kitti("image_2/000001.png") +
                      " --cloud " + d + "/cloud_binary.ply --camera " + d + "/wrong_size.yaml --out " + out,
                  log),
              1);
    EXPECT_NE(read_file(log).find("wrong_size.yaml"), std::string::npos) << read_file(log);
    // depth refuses the same mismatch (it used the YAML's intrinsics at the image's size).
    EXPECT_EQ(cli("depth --image " + kitti("image_2/000001.png") + " --cloud " + d + "/cloud_binary.ply --camera " + d +
                      "/wrong_size.yaml --sparse " + d + "/s.png --dense " + d + "/d.png",
                  log),
              2);
    EXPECT_NE(read_file(log).find("the camera is 11242x375, the image 1242x375"), std::string::npos) << read_file(log);
}

TEST(PointClouds, CameraYamlErrorsNameTheKey) {
    const std::string d = std::string(OFFNET_BINARY_DIR) + "/point_clouds/yaml";
    fs::create_directories(d);
    const std::string base =
        "image_width: 64\nimage_height: 32\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [50, 0, 32, 0, 50, 16, 0, "
        "0, 1]\n";
    const std::string extr = "lidar_to_camera:\n  rows: 4\n  cols: 4\n  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n";
    const struct {
        const char* name;
        std::string text;
        const char* says;
    } cases[] = {
        {"good", base + extr, ""},
        {"no_extrinsics", base, "lidar_to_camera"},
        {"distorted", base + "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.1, 0, 0, 0, 0]\n" + extr,
         "distortion"},
        {"short_matrix", "image_width: 64\nimage_height: 32\ncamera_matrix: {rows: 3, cols: 3, data: [1, 2]}\n" + extr,
         "camera_matrix"},
        {"deep", base + extr + "x: " + std::string(100, '[') + std::string(100, ']') + "\n", "nested"},
        {"alias", base + "a: &anchor [1]\nb: *anchor\n" + extr, "alias"},
        {"not_yaml", "{{{{\n", "camera YAML"},
        {"rigid", base + "lidar_to_camera:\n  rows: 4\n  cols: 4\n  data: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1]\n",
         "rigid"},
        // A scaled "rotation" (1000 I) and a mirror (det -1) are no rigid transforms.
        {"scaled",
         base + "lidar_to_camera:\n  rows: 4\n  cols: 4\n  data: [1000,0,0,0, 0,1000,0,0, 0,0,1000,0, 0,0,0,1]\n",
         "not orthonormal"},
        {"mirror", base + "lidar_to_camera:\n  rows: 4\n  cols: 4\n  data: [-1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n",
         "determinant"},
        // A key twice (yaml-cpp answers with one copy) and a ragged list of rows (every later
        // number would shift) are refused, not read one way of two.
        {"key_twice", base + extr + "image_width: 128\n", "key 'image_width' appears twice"},
        {"nested_key_twice",
         base + "lidar_to_camera:\n  rows: 4\n  rows: 4\n  cols: 4\n  data: [1,0,0,0, 0,1,0,0, "
                "0,0,1,0, 0,0,0,1]\n",
         "key 'rows' appears twice"},
        {"ragged", base + "lidar_to_camera: [[1,0,0], [0,0,1,0,0], [0,0,1,0], [0,0,0,1]]\n", "row 0 has 3 numbers"},
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        const std::string path = d + "/" + c.name + ".yaml";
        std::ofstream(path) << c.text;
        if (std::string(c.says).empty()) {
            const CameraYaml cam = read_camera_yaml(path);
            EXPECT_EQ(cam.width, 64);
            EXPECT_EQ(cam.intrinsics().cx, 32.0f);
            EXPECT_EQ(cam.source, "camera_matrix");
            continue;
        }
        try {
            read_camera_yaml(path);
            ADD_FAILURE() << "accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        }
    }
}

// A header that says one thing twice (two FIELDS lines, a field named twice, two vertex elements,
// a property twice) is refused: the reader would otherwise take one copy of two silently. A
// binary_compressed cloud that would inflate past 64x or 256 MiB is a bomb, refused before any
// allocation.
TEST(PointClouds, HeadersThatSayAThingTwiceAndBombsAreRefused) {
    const std::string d = std::string(OFFNET_BINARY_DIR) + "/point_clouds/twice";
    fs::create_directories(d);
    const std::string pcd_tail =
        "SIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3 4\n";
    const std::string ply_vertex = "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n";
    // binary_compressed x, y, z float: POINTS * 12 bytes inflated from `compressed` (zeros: only
    // the sizes are read before the refusal).
    const auto bomb = [](uint32_t points, uint32_t compressed) {
        std::string b = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
                        std::to_string(points) + "\nHEIGHT 1\nPOINTS " + std::to_string(points) +
                        "\nDATA binary_compressed\n";
        const uint32_t uncompressed = points * 12;
        b.append(reinterpret_cast<const char*>(&compressed), 4).append(reinterpret_cast<const char*>(&uncompressed), 4);
        return b.append(compressed, '\0');
    };
    const struct {
        const char* name;
        std::string text;
        const char* says;
    } cases[] = {
        {"fields_twice.pcd", "VERSION 0.7\nFIELDS x x y z\n" + pcd_tail, "FIELDS names a field twice"},
        {"two_fields_lines.pcd", "VERSION 0.7\nFIELDS x y z w\nFIELDS w z y x\n" + pcd_tail,
         "header line FIELDS appears twice"},
        {"two_vertex_elements.ply", "ply\nformat ascii 1.0\n" + ply_vertex + ply_vertex + "end_header\n1 2 3\n4 5 6\n",
         "element vertex appears twice"},
        {"property_twice.ply",
         "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nproperty float y\n"
         "property float z\nend_header\n1 2 3 4\n",
         "has property x twice"},
        {"bomb_ratio.pcd", bomb(1000000, 100000), "would inflate to 12000000 (at most 64x"},
        {"bomb_size.pcd", bomb(25000000, 5000000), "would inflate to 300000000"},  // 60x, past 256 MiB
    };
    for (const auto& c : cases) {
        SCOPED_TRACE(c.name);
        const std::string path = d + "/" + c.name;
        std::ofstream(path, std::ios::binary) << c.text;
        try {
            read_point_cloud(path, 4);
            ADD_FAILURE() << "accepted";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find(c.says), std::string::npos) << e.what();
        }
    }
}
