// The subcommand table: name, one-line summary, usage, description and flags of each.
#include "apps/app_common.hpp"
#include "apps/cli.hpp"

namespace offnet::cli {

const std::vector<Command>& commands() {
    static const std::vector<Command> table = {
        {"devices", "list Vulkan devices with their limits", "[--json]",
         "Lists every Vulkan device: index, name, type, driver, API version, subgroup size, shared\n"
         "memory, max storage buffer range and fp16 support. Use the index or a name substring\n"
         "with --device in other subcommands.",
         {{"json", nullptr, "print JSON instead of a table"}},
         run_devices},
        {"net", "run the network on rgb/sn .npy tensors, write logits .npy",
         "--weights W --rgb rgb.npy --sn sn.npy --out logits.npy [--device DEV]",
         "Runs OFF-Net (spec section 2) on 1x3xHxW float32 inputs (H, W multiples of 32) and writes the\n"
         "1x2x(H/4)x(W/4) float32 logits. The encoder size (b1..b5) is read off the checkpoint.\n"
         "W is a torch.save(state_dict) file of the published training code or a .safetensors file.",
         {{"weights", "W", "checkpoint (.pth zip or .safetensors)", true},
          {"rgb", "FILE", "rgb input, 1x3xHxW float32 .npy in [0, 1]", true},
          {"sn", "FILE", "surface normal input, 1x3xHxW float32 .npy", true},
          {"out", "FILE", "where to write the logits .npy", true},
          device_flag()},
         run_net},
        {"convert", "convert a checkpoint to safetensors", "IN OUT",
         "Reads a PyTorch checkpoint (torch.save of the state_dict, zip format) or a safetensors file,\n"
         "checks it against the OFF-Net architecture and writes it as safetensors.",
         {},
         run_convert},
        {"bench", "benchmark the network (median ms, fps, per-stage GPU time)",
         "[--weights W | --variant b2 --seed S] [--size 1280x704] [--device DEV] [--rounds N] [--json F] [--compare-torch]",
         "Times the recorded forward pass after a warm-up: per-stage GPU timestamps, total wall time\n"
         "(median/min/max), frames per second, parameter count and device memory. Without --weights a\n"
         "seeded random checkpoint of --variant is used. --compare-torch also times PyTorch's eager CPU\n"
         "forward of the same weights (scripts/bench_torch.py, 2 threads) and prints the ratio.",
         {{"weights", "W", "checkpoint; default a seeded random one"},
          {"variant", "bN", "encoder size of the random checkpoint (default b2)"},
          {"seed", "N", "seed of the random checkpoint (default 0)"},
          {"size", "WxH", "network input size (default 1280x704)"},
          device_flag(),
          {"rounds", "N", "timed rounds after the warm-up (default 3)"},
          {"torch-rounds", "N", "timed PyTorch rounds (default 2)"},
          {"compare-torch", nullptr, "also time PyTorch 1.13 eager on the CPU and print the ratio"},
          {"profile", nullptr, "GPU time per op kind and stage instead of per stage"},
          json_flag()},
         run_bench},
        {"depth", "LiDAR scan -> sparse and dense depth PNGs",
         "--lidar L.bin --calib C.txt [--format orfd|kitti] [--image IMG | --size WxH] --sparse S.png --dense D.png",
         "Projects a LiDAR scan into the camera (spec section 4): keeps points in front of the car\n"
         "(ORFD: p_car.y >= 0; KITTI: x >= 0) and of the camera, pixel = round-half-even(su/s) - 1.\n"
         "Sparse depth: nearest point per pixel. Dense depth: linear interpolation over the Delaunay\n"
         "triangulation of the points' pixels (triangulated on the host, rasterized on the device),\n"
         "0 outside their convex hull. Both written as uint16 PNG of depth * 256 (ORFD convention).\n"
         "ORFD: lidar_data/*.bin (5 floats per point) with its calib/*.txt (cam_K, cam_RT, lidar_R,\n"
         "lidar_T), image 1280x720 unless --size/--image. KITTI: velodyne/*.bin (4 floats per point)\n"
         "with calib/*.txt (P2, R0_rect, Tr_velo_to_cam); the image size is required (--image takes it\n"
         "from the frame's image_2 picture).",
         {{"lidar", "L.bin", "LiDAR scan (float32 records)", true},
          {"calib", "C.txt", "calibration file of the same frame", true},
          {"format", "orfd|kitti", "dataset layout of --lidar and --calib (default orfd)"},
          {"image", "IMG", "take the image size from this picture (KITTI image_2/*.png)"},
          {"size", "WxH", "image size (default 1280x720 for ORFD)"},
          {"sparse", "S.png", "output: sparse depth, uint16 PNG of depth * 256", true},
          {"dense", "D.png", "output: dense depth, uint16 PNG of depth * 256", true},
          {"device", "SEL", "Vulkan device: index or name substring (see offnet devices)"},
          {"cpu", nullptr, "run the CPU reference instead of the device"},
          {"quiet", nullptr, "print nothing on success"}},
         run_depth},
        {"normals", "dense depth PNG -> SNE surface normals (.npy, .png)",
         "--depth D.png --calib C.txt [--format orfd|kitti] [--no-cy-shift] --out n.npy [--png n.png]",
         "Computes SNE surface normals (spec section 3) at the depth's own resolution and writes them\n"
         "as a 3xHxW float32 NumPy file, channels (nx, ny, nz); fallback pixels are (0, 0, -1).\n"
         "--png also writes the picture (n + 1) / 2 * 255 (RGB = nx, ny, nz).\n"
         "ORFD (default): depth PNG = metres * 256, intrinsics from cam_K, cy shifted by -8 as the\n"
         "published loader does (--no-cy-shift turns that off). KITTI: intrinsics from P2, depth PNG\n"
         "= metres * 1000 (the KITTI road SNE convention), no cy shift.",
         {{"depth", "D.png", "dense depth, 16-bit single-channel PNG", true},
          {"calib", "C.txt", "calibration file (ORFD calib/*.txt or KITTI calib)", true},
          {"format", "orfd|kitti", "calibration layout and defaults (default orfd)"},
          {"depth-scale", "S", "PNG value per metre (default 256 for orfd, 1000 for kitti)"},
          {"no-cy-shift", nullptr, "do not apply the ORFD loader's cy = K12 - 8"},
          {"out", "n.npy", "output: 3xHxW float32 normals", true},
          {"png", "n.png", "output: normals picture (n + 1) / 2 * 255"},
          {"device", "SEL", "Vulkan device: index or name substring (see offnet devices)"},
          {"cpu", nullptr, "run the CPU reference instead of the device"},
          {"quiet", nullptr, "print nothing on success"}},
         run_normals},
    };
    return table;
}

}  // namespace offnet::cli
