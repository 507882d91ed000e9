// offnet depth: LiDAR scan -> sparse and dense depth PNGs (spec section 4) on a Vulkan device
// (FramePipeline) or, with --cpu, on the CPU reference.
#include <chrono>
#include <cstdio>
#include <memory>
#include <optional>

#include "app_common.hpp"
#include "cli.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/network.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet::cli {

int run_depth(const Args& args) {
    const std::string format = args.get("format", "orfd");
    if (format != "orfd" && format != "kitti") throw UsageError("--format expects orfd or kitti, got '" + format + "'");
    const bool kitti = format == "kitti";
    require_image_output(args.get("sparse"), "--sparse", true);
    require_image_output(args.get("dense"), "--dense", true);
    require_output_location(args.get("sparse"), "--sparse");
    require_output_location(args.get("dense"), "--dense");
    // --cloud/--camera: the ROS-style inputs (.pcd/.ply, camera_info YAML); --lidar/--calib the
    // dataset layouts. Either flag of each pair, not both.
    if (args.has("lidar") == args.has("cloud")) throw UsageError("give one of --lidar L.bin and --cloud C.pcd|C.ply");
    if (args.has("calib") == args.has("camera")) throw UsageError("give one of --calib C.txt and --camera K.yaml");
    const std::string scan = args.has("cloud") ? args.get("cloud") : args.get("lidar");
    std::optional<CameraYaml> camera;
    if (args.has("camera")) camera = read_camera_yaml(args.get("camera"));
    int width = camera ? camera->width : 1280, height = camera ? camera->height : 720;  // else the ORFD camera
    const bool has_size = args.get_size("size", width, height);
    if (args.has("image") && has_size) throw UsageError("give --image or --size, not both");
    if (args.has("image")) {
        const ImageU8 img = read_rgb(args.get("image"));
        width = img.width, height = img.height;
    } else if (kitti && !has_size && !camera) {
        throw UsageError("--format kitti needs the image size: --image IMG (KITTI images vary by drive) or --size WxH");
    }
    // The YAML's intrinsics are in its own image's pixels: another size would project with the
    // wrong camera (infer refuses the same mismatch).
    if (camera && (camera->width != width || camera->height != height))
        throw UsageError(args.get("camera") + ": the camera is " + std::to_string(camera->width) + "x" +
                         std::to_string(camera->height) + ", the image " + std::to_string(width) + "x" +
                         std::to_string(height) + (args.has("image") ? " (--image)" : " (--size)") +
                         ": give the image the camera calibrated, or its YAML");

    const auto t0 = std::chrono::steady_clock::now();
    FrameConfig cfg;
    cfg.width = width, cfg.height = height;
    cfg.compute_normals = false;
    if (camera) {
        cfg.intrinsics = camera->intrinsics();
        cfg.projection = camera_projection(*camera, width, height);
    } else if (kitti) {
        const KittiCalib c = read_kitti_calib(args.get("calib"));
        cfg.intrinsics = c.intrinsics();
        cfg.projection = kitti_projection(c, width, height);
    } else {
        const OrfdCalib c = read_orfd_calib(args.get("calib"));
        cfg.intrinsics = c.intrinsics();
        cfg.projection = orfd_projection(c, width, height);
    }
    const PointCloud cloud = read_point_cloud(scan, kitti ? 4 : 5);
    FrameInputs in;
    in.lidar = &cloud;
    std::string where;
    const FrameResults r = run_frame_pipeline(args, cfg, in, where);
    write_depth_png(args.get("sparse"), r.sparse, 256.0f);
    write_depth_png(args.get("dense"), r.dense, 256.0f);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    size_t filled = 0, covered = 0;
    for (float d : r.sparse.data) filled += d != 0;
    for (float d : r.dense.data) covered += d != 0;
    if (filled == 0)
        std::fprintf(stderr,
                     "offnet depth: warning: no point of %s lands in the %dx%d image (wrong --format or calib?)\n",
                     scan.c_str(), width, height);
    if (!args.has("quiet")) {
        std::printf(
            "%zu points (%zu dropped as non-finite), %dx%d: %zu sparse pixels, %zu dense pixels (%s, %.0f ms)\n",
            cloud.size(), cloud.dropped_nonfinite, width, height, filled, covered, where.c_str(), ms);
        for (const auto& s : r.stage_times) std::printf("  %-20s %8.2f ms\n", s.stage.c_str(), s.ms);
    }
    return 0;
}

}  // namespace offnet::cli
