// The offnet depth / normals subcommands, run as the built binary (OFFNET_CLI): outputs exist and
// equal the library's results; bad input exits 1 naming the file, bad flags exit 2.
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "support/sensor_test_util.hpp"

using namespace offnet;
using offnet_test::data_path;
using offnet_test::scratch;

namespace {

struct RunResult {
    int code = -1;
    std::string out;  // stdout + stderr
};

// `env` (e.g. "OFFNET_DEVICE_LIMITS=minimum") goes before the command.
RunResult run_cli(const std::string& args, const std::string& env = "") {
    const std::string log = scratch("cli_log.txt");
    const std::string cmd = env + " " + std::string(OFFNET_CLI) + " " + args + " >" + log + " 2>&1";
    const int st = std::system(cmd.c_str());
    RunResult r;
    r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::ifstream f(log);
    std::stringstream ss;
    ss << f.rdbuf();
    r.out = ss.str();
    return r;
}

bool exists(const std::string& p) { return std::ifstream(p).good(); }

// The PNG a depth map becomes: round(depth * 256) as read back (scale 1 = raw values).
Tensor quantized(const Tensor& d) {
    Tensor q = d;
    for (float& v : q.data) v = std::min(65535.0f, std::nearbyint(v * 256.0f));
    return q;
}

const std::string kKitti = "kitti-object/training/";
const std::string kOrfd = "orfd-examples/y0613_1242/";

}  // namespace

TEST(CliSensor, DepthOnKittiScanMatchesLibrary) {
    const std::string velo = data_path(kKitti + "velodyne/000001.bin"), calib = data_path(kKitti + "calib/000001.txt"),
                      image = data_path(kKitti + "image_2/000001.png");
    const std::string sp = scratch("k_sparse.png"), dp = scratch("k_dense.png");
    const RunResult r = run_cli("depth --lidar " + velo + " --calib " + calib + " --format kitti --image " + image +
                                " --sparse " + sp + " --dense " + dp);
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_TRUE(exists(sp) && exists(dp));
    const ImageU8 img = read_rgb(image);
    const ProjectedPoints pts =
        project_points(read_lidar_bin(velo, 4), kitti_projection(read_kitti_calib(calib), img.width, img.height));
    const Tensor want_sparse = quantized(sparse_depth(pts, img.width, img.height));
    const Tensor want_dense = quantized(dense_depth(pts, img.width, img.height));
    EXPECT_EQ(read_depth_png(sp, 1.0f).data, want_sparse.data);
    EXPECT_EQ(read_depth_png(dp, 1.0f).data, want_dense.data);
    // --cpu gives the same files.
    const std::string sp2 = scratch("k_sparse_cpu.png"), dp2 = scratch("k_dense_cpu.png");
    ASSERT_EQ(run_cli("depth --cpu --quiet --lidar " + velo + " --calib " + calib + " --format kitti --image " + image +
                      " --sparse " + sp2 + " --dense " + dp2)
                  .code,
              0);
    EXPECT_EQ(read_depth_png(sp2, 1.0f).data, want_sparse.data);
    EXPECT_EQ(read_depth_png(dp2, 1.0f).data, want_dense.data);
}

TEST(CliSensor, NormalsOnOrfdDepthMatchesLibrary) {
    const std::string ts = "1623721492091";
    const std::string depth = data_path(kOrfd + "dense_depth/" + ts + ".png"),
                      calib = data_path(kOrfd + "calib/" + ts + ".txt");
    const std::string npy = scratch("o_normals.npy"), png = scratch("o_normals.png");
    const RunResult r = run_cli("normals --depth " + depth + " --calib " + calib + " --out " + npy + " --png " + png);
    ASSERT_EQ(r.code, 0) << r.out;
    ASSERT_TRUE(exists(npy) && exists(png));
    const Tensor got = load_npy(npy);
    const Tensor want = sne_normals_ref(read_depth_png(depth, 256.0f), read_orfd_calib(calib).intrinsics(), true);
    ASSERT_EQ(got.shape, (std::vector<int64_t>{3, 720, 1280}));
    const size_t plane = got.data.size() / 3;
    size_t within = 0, fallback_mismatch = 0;
    for (size_t p = 0; p < plane; ++p) {
        float m = 0;
        for (int c = 0; c < 3; ++c) m = std::max(m, std::fabs(got.data[c * plane + p] - want.data[c * plane + p]));
        within += m <= 1e-4f;
        auto fb = [&](const Tensor& t) {
            return t.data[p] == 0 && t.data[plane + p] == 0 && t.data[2 * plane + p] == -1;
        };
        fallback_mismatch += fb(got) != fb(want);
    }
    EXPECT_GE(double(within) / plane, 0.999);
    EXPECT_EQ(fallback_mismatch, 0u);
    const ImageU8 pic = read_rgb(png);
    EXPECT_EQ(pic.width, 1280);
    EXPECT_EQ(pic.height, 720);
    // --cpu matches the reference bit for bit.
    const std::string npy_cpu = scratch("o_normals_cpu.npy");
    ASSERT_EQ(run_cli("normals --cpu --quiet --depth " + depth + " --calib " + calib + " --out " + npy_cpu).code, 0);
    EXPECT_EQ(load_npy(npy_cpu).data, want.data);
}

TEST(CliSensor, BadInputExitsOneNamingTheFile) {
    const std::string calib = data_path(kOrfd + "calib/1623721491895.txt");
    const std::string missing = scratch("no_such_scan.bin");
    RunResult r = run_cli("depth --lidar " + missing + " --calib " + calib + " --sparse " + scratch("a.png") +
                          " --dense " + scratch("b.png"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find(missing), std::string::npos) << r.out;
    // A calibration file given as the depth PNG.
    r = run_cli("normals --depth " + calib + " --calib " + calib + " --out " + scratch("n.npy"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find(calib), std::string::npos) << r.out;
    // A depth PNG given as the calibration.
    const std::string depth = data_path(kOrfd + "dense_depth/1623721491895.png");
    r = run_cli("normals --depth " + depth + " --calib " + depth + " --out " + scratch("n.npy"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find(depth), std::string::npos) << r.out;
    // An 8-bit RGB picture as depth.
    const std::string rgb = data_path(kOrfd + "image_data/1623721491895.png");
    r = run_cli("normals --depth " + rgb + " --calib " + calib + " --out " + scratch("n.npy"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find(rgb), std::string::npos) << r.out;
}

// A size the tool takes but the device cannot hold in one frame is refused before anything is
// allocated, in the device's terms (its maxStorageBufferRange), with a size that fits and the way
// out. At the Vulkan minimum, 2^27 bytes (OFFNET_DEVICE_LIMITS=minimum, so that any driver is
// judged by it: SwiftShader's own 1 GiB holds 4096x4096), 11184810 pixels of 12-byte normals.
TEST(CliSensor, SizePastTheDeviceLimitSaysSoInTheUsersTerms) {
    const std::string velo = data_path(kKitti + "velodyne/000001.bin"), calib = data_path(kKitti + "calib/000001.txt");
    const std::string files = " --lidar " + velo + " --calib " + calib + " --sparse " + scratch("big_s.png") +
                              " --dense " + scratch("big_d.png");
    for (const char* size : {"4096x4096", "8192x8192"}) {
        const RunResult r =
            run_cli("depth --format kitti --size " + std::string(size) + files, "OFFNET_DEVICE_LIMITS=minimum");
        EXPECT_EQ(r.code, 1) << r.out;
        EXPECT_NE(r.out.find("takes in one frame: at most 11184810 pixels (its maxStorageBufferRange, 134217728 bytes"),
                  std::string::npos)
            << r.out;
        EXPECT_NE(r.out.find("or run the CPU reference (--cpu)"), std::string::npos) << r.out;
        EXPECT_EQ(r.out.find("frame.normals"), std::string::npos) << "an internal buffer name reached the message";
    }
}

TEST(CliSensor, BadFlagsExitTwo) {
    EXPECT_EQ(run_cli("depth --lidar a.bin --calib c.txt --sparse s.png").code, 2);  // --dense missing
    EXPECT_EQ(run_cli("depth --lidar a --calib c --sparse s --dense d --format velodyne").code, 2);
    EXPECT_EQ(run_cli("depth --lidar a --calib c --sparse s --dense d --format kitti").code, 2);  // no image size
    EXPECT_EQ(run_cli("depth --lidar a --calib c --sparse s --dense d --size 12x").code, 2);
    EXPECT_EQ(run_cli("normals --depth d.png --calib c.txt --out n.npy --bogus").code, 2);
    EXPECT_EQ(run_cli("normals --depth d.png --calib c.txt --out n.npy --depth-scale -3").code, 2);
    const RunResult h = run_cli("normals --help");
    EXPECT_EQ(h.code, 0);
    EXPECT_NE(h.out.find("--no-cy-shift"), std::string::npos);
}

// A calib of the other dataset's layout says which --format reads it, rather than only naming a
// missing key; a binary file given as a calib is "not text", its bytes never shown raw.
TEST(CliSensor, CalibOfTheOtherFormatNamesTheFormatFlag) {
    const std::string kitti_calib = data_path(kKitti + "calib/000001.txt"),
                      orfd_calib = data_path(kOrfd + "calib/1623721491895.txt"),
                      orfd_depth = data_path(kOrfd + "dense_depth/1623721491895.png");
    RunResult r =
        run_cli("normals --cpu --depth " + orfd_depth + " --calib " + kitti_calib + " --out " + scratch("n_fmt.npy"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("missing key 'cam_K'"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("--format kitti"), std::string::npos) << r.out;
    r = run_cli("normals --cpu --format kitti --depth " + orfd_depth + " --calib " + orfd_calib + " --out " +
                scratch("n_fmt.npy"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("--format orfd"), std::string::npos) << r.out;

    const std::string garbage = scratch("garbage_calib.txt");
    std::ofstream(garbage, std::ios::binary) << std::string("\xff\xfe: 1 2\n\xff\xfe: 3\n", 12);
    r = run_cli("normals --cpu --depth " + orfd_depth + " --calib " + garbage + " --out " + scratch("n_fmt.npy"));
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("line 1 holds byte \\xff, not text"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find('\xff'), std::string::npos) << "a raw byte of the file reached the message";
}

// Without --size a KITTI image (1242x375) runs at its own size rounded to the model's multiple
// rather than stretched to ORFD's 1280x704; with a --size of another shape a note says it
// stretches. The masks are written at the image's own size either way.
TEST(CliSensor, NetworkSizeFollowsTheImageUnlessGiven) {
    const std::string frame = " --model geometric --format kitti --image " + data_path(kKitti + "image_2/000001.png") +
                              " --lidar " + data_path(kKitti + "velodyne/000001.bin") + " --calib " +
                              data_path(kKitti + "calib/000001.txt") + " --out " + scratch("kitti_size");
    RunResult r = run_cli("infer" + frame);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("the image is 1242x375: the network runs at 1248x384"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("stretches"), std::string::npos) << r.out;
    // A PNG's IHDR: width and height as big-endian u32 at bytes 16 and 20.
    std::ifstream png(scratch("kitti_size") + "/000001_mask.png", std::ios::binary);
    unsigned char ihdr[24] = {};
    png.read(reinterpret_cast<char*>(ihdr), 24);
    auto be32 = [&](int at) { return (ihdr[at] << 24) | (ihdr[at + 1] << 16) | (ihdr[at + 2] << 8) | ihdr[at + 3]; };
    EXPECT_EQ(be32(16), 1242);
    EXPECT_EQ(be32(20), 375);
    r = run_cli("infer --size 1280x704" + frame);
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("--size 1280x704 stretches the 1242x375 image"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("the network runs at"), std::string::npos) << r.out;
}
