// offnet normals: dense depth PNG -> SNE surface normals (spec section 3) as 3xHxW float32 .npy
// (and optionally a PNG picture), on a Vulkan device or, with --cpu, on the CPU reference.
#include <chrono>
#include <cstdio>

#include "app_common.hpp"
#include "cli.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/network.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet::cli {

int run_normals(const Args& args) {
    require_output_location(args.get("out"), "--out");
    if (args.has("png")) {
        require_image_output(args.get("png"), "--png", false);
        require_output_location(args.get("png"), "--png");
    }
    const std::string format = args.get("format", "orfd");
    if (format != "orfd" && format != "kitti") throw UsageError("--format expects orfd or kitti, got '" + format + "'");
    const bool kitti = format == "kitti";
    const double scale = args.get_double("depth-scale", kitti ? 1000.0 : 256.0);
    if (!(scale > 0)) throw UsageError("--depth-scale must be positive");

    const auto t0 = std::chrono::steady_clock::now();
    FrameConfig cfg;
    cfg.intrinsics =
        kitti ? read_kitti_calib(args.get("calib")).intrinsics() : read_orfd_calib(args.get("calib")).intrinsics();
    cfg.shift_cy_by_8 = !kitti && !args.has("no-cy-shift");
    // Which published SNE: ORFD's (OFF-Net's; default), SNE-RoadSeg's original (Y <= 0 masked),
    // or the engine's earlier two-tap gradients.
    const std::string sne = args.get("sne", "orfd");
    if (sne != "orfd" && sne != "roadseg" && sne != "two-tap")
        throw UsageError("--sne expects orfd, roadseg or two-tap, got '" + sne + "'");
    cfg.sne.mask_nonpositive_y = sne == "roadseg";
    if (sne == "two-tap") cfg.sne.gradient = SneGradient::TwoTap;
    const std::string depth_path = args.get("depth");
    const Tensor depth = read_depth_png(depth_path, static_cast<float>(scale));
    cfg.width = static_cast<int>(depth.dim(1));
    cfg.height = static_cast<int>(depth.dim(0));
    FrameInputs in;
    in.dense_depth = &depth;
    std::string where;
    const FrameResults r = run_frame_pipeline(args, cfg, in, where);
    save_npy(args.get("out"), r.normals);
    if (args.has("png")) write_rgb_png(args.get("png"), normals_to_rgb_image(r.normals));
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!args.has("quiet")) {
        const size_t plane = r.normals.data.size() / 3;
        size_t fallback = 0;
        for (size_t p = 0; p < plane; ++p)
            fallback += r.normals.data[p] == 0 && r.normals.data[plane + p] == 0 && r.normals.data[2 * plane + p] == -1;
        std::printf("%s: %dx%d normals, %zu fallback (0, 0, -1) pixels, cy shift %s (%s, %.0f ms)\n",
                    depth_path.c_str(), cfg.width, cfg.height, fallback, cfg.shift_cy_by_8 ? "-8" : "off",
                    where.c_str(), ms);
        for (const auto& s : r.stage_times) std::printf("  %-20s %8.2f ms\n", s.stage.c_str(), s.ms);
    }
    return 0;
}

}  // namespace offnet::cli
