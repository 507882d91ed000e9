// The subcommand table: name, one-line summary, usage, description and flags of each.
#include <string>

#include "app_common.hpp"
#include "cli.hpp"
#include "frames.hpp"

namespace offnet::cli {
namespace {
// net's --help: the size rule and each model's inputs and outputs, from the registry.
const char* net_description() {
    static const std::string text = [] {
        std::string s = "Runs the network of the checkpoint on 1x3xHxW float32 inputs and writes its float32 logits.\n"
                        "H and W: " +
                        network_size_rule() + ". Each model:\n";
        for (const ModelInfo& m : every_architecture()) {
            const std::string out = m.output_divisor == 1 ? "HxW"
                                                          : "(H/" + std::to_string(m.output_divisor) + ")x(W/" +
                                                                std::to_string(m.output_divisor) + ")";
            s += "  " + m.short_name + ": " + m.name + ", takes " + m.second_input_flag() + ", gives 1x" +
                 std::to_string(m.num_classes) + "x" + out + ";\n";
        }
        return s + "--depth is 1x1xHxW (depth PNG / 65535). Giving the other flag is a usage error. W is a\n"
                   "torch.save(state_dict) file of the published training code (zip or the pre-1.6 format) or a\n"
                   ".safetensors file (offnet random-weights writes both).";
    }();
    return text.c_str();
}

// convert's --help: the architectures a checkpoint may hold, from the registry.
const char* convert_description() {
    static const std::string text =
        std::string("Reads a PyTorch checkpoint (torch.save of the state_dict: zip, or the pre-1.6 legacy format\n"
                    "that PyTorch 1.1 wrote) or a safetensors file, checks it against the architecture its entries\n"
                    "name (") +
        short_names(", ") + ") and writes it as safetensors.";
    return text.c_str();
}

// infer's --help: the models it runs, from the registry.
const char* infer_description() {
    static const std::string text =
        std::string("Runs the sensor pipeline (LiDAR -> depth -> SNE normals, or from a dense depth PNG) and\n"
                    "the checkpoint's network or the geometric baseline, and writes per frame, at the image's\n"
                    "resolution: <ts>_mask.png (255 = traversable), <ts>_prob.png (probability picture, spec\n"
                    "section 5) and <ts>_overlay.png (RGB | normals | freespace in green, like the published demo).\n"
                    "PATH is an ORFD root (frames of --split) or one sequence folder. Frames with a missing file\n"
                    "are reported and skipped (--strict: exit 1 if any). The networks: ") +
        short_names(", ") + "; the pipeline makes the\ninput each takes.";
    return text.c_str();
}

// The --sn / --depth help, naming the models that take the input (the registry's rows).
const char* second_input_help(SecondInput input) {
    static const std::string normals =
        std::string("surface normal input, 1x3xHxW float32 .npy (") + models_taking(SecondInput::Normals) + ")";
    static const std::string depth =
        std::string("depth input, 1x1xHxW float32 .npy (") + models_taking(SecondInput::Depth) + ")";
    return input == SecondInput::Normals ? normals.c_str() : depth.c_str();
}

std::vector<FlagSpec> cat(std::vector<FlagSpec> a, const std::vector<FlagSpec>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}
}  // namespace

// Every subcommand takes --quiet and --verbose (set_verbosity); the table lists them once here.
std::vector<Command> with_common_flags(std::vector<Command> table) {
    for (auto& c : table)
        for (const FlagSpec& common :
             {FlagSpec{"quiet", nullptr, "no progress or notes on stderr (results and errors stay)"},
              FlagSpec{"verbose", nullptr,
                       "more detail on stderr: the device chosen, and each frame's stage times"
                       " where there are frames"}}) {
            bool present = false;
            for (const auto& f : c.flags) present = present || std::string(f.name) == common.name;
            if (!present) c.flags.push_back(common);
        }
    return table;
}

const std::vector<Command>& commands() {
    static const std::vector<Command> table = with_common_flags({
        {"devices",
         "list Vulkan devices with their limits",
         "[--json]",
         "Lists every Vulkan device: index, name, type, driver, API version, subgroup size, shared\n"
         "memory, max storage buffer range and fp16 support. Use the index or a name substring\n"
         "with --device in other subcommands.",
         {{"json", nullptr, "print JSON instead of a table"}},
         run_devices},
        {"net",
         "run a network on rgb + normals (or depth) .npy tensors, write logits .npy",
         "--weights W --rgb rgb.npy (--sn sn.npy | --depth depth.npy) --out logits.npy [--device DEV]",
         net_description(),

         {{"weights", "W", "checkpoint (.pth zip or legacy, or .safetensors)", true},
          {"rgb", "FILE", "rgb input, 1x3xHxW float32 .npy in [0, 1]", true},
          {"sn", "FILE", second_input_help(SecondInput::Normals)},
          {"depth", "FILE", second_input_help(SecondInput::Depth)},
          {"out", "FILE", "where to write the logits .npy", true},
          device_flag()},
         run_net},
        {"convert", "convert a checkpoint to safetensors", "IN OUT", convert_description(), {}, run_convert, 2},
        {"random-weights",
         "write a seeded random checkpoint of a known network (to try the tool without weights)",
         "--model ARCH --out W.pth|W.safetensors [--seed N]",
         "Writes a checkpoint of ARCH with seeded random weights, with the entry names and shapes of the\n"
         "published training code: .pth is torch.save's zip format (torch.load + load_state_dict read it),\n"
         ".safetensors the safetensors format. Every subcommand that takes --weights takes it.\n"
         "Random weights make meaningless masks: they are for trying the tool, timing it and checking a\n"
         "driver. (infer, eval, demo and bench also take --variant ARCH to use one without a file.)",
         {{"model", architecture_placeholder(),
           "the network (b1..b5: OFF-Net's encoder sizes; b2-s1..b2-sum, b2-depth: its ablation variants)", true},
          {"out", "W", "the checkpoint to write: .pth/.pt/.ckpt (torch zip) or .safetensors", true},
          {"seed", "N", "seed of the random weights (default 0)"}},
         run_random_weights},
        {"bench",
         "benchmark the network (median ms, fps, per-stage GPU time)",
         "[--weights W | --variant b2 --seed S] [--size 1280x704] [--device DEV] [--rounds N] [--json F] "
         "[--compare-torch]\n"
         "       offnet bench --ops [--op NAME] [--rounds N] [--device DEV]\n"
         "       offnet bench --sensor-only [--size 1280x704] [--rounds N] [--device DEV]",
         "Times the recorded forward pass after a warm-up: per-stage GPU timestamps, total wall time\n"
         "(median/min/max), frames per second, parameter count and device memory. Without --weights a\n"
         "seeded random checkpoint of --variant is used. --compare-torch also times PyTorch's eager CPU\n"
         "forward of the same weights (scripts/bench/bench_torch.py, 2 threads) and prints the ratio.\n"
         "It also times the sensor pipeline on the bundled ORFD frame (--no-sensor skips it;\n"
         "--sensor-only times just that, stage by stage). --ops times each hot kernel alone at the\n"
         "network's shapes instead (GFLOP/s, GB/s).",
         {{"weights", "W", "checkpoint; default a seeded random one"},
          {"variant", architecture_placeholder(), "a seeded random checkpoint of this network (default b2)"},
          {"seed", "N", "seed of the random checkpoint (default 0)"},
          {"size", "WxH", "network input size (default 1280x704)"},
          device_flag(),
          {"rounds", "N", "timed rounds after the warm-up (default 3)"},
          {"torch-rounds", "N", "timed PyTorch rounds (default 2)"},
          {"compare-torch", nullptr, "also time PyTorch 1.13 eager on the CPU and print the ratio"},
          {"profile", nullptr, "GPU time, GFLOP/s and GB/s per op kind and stage instead of per stage"},
          {"ops", nullptr, "time each hot kernel alone at the network's stage-1 shapes instead"},
          {"no-sensor", nullptr, "skip timing the sensor pipeline on the bundled ORFD frame"},
          {"sensor-only", nullptr, "time only the sensor pipeline, with its stages (no network)"},
          {"fp16-storage", nullptr, "store weights and activations as fp16 (fp32 arithmetic)"},
          {"op", "NAME", "with --ops: only the kernels whose name contains NAME"},
          json_flag()},
         run_bench},
        {"depth",
         "LiDAR scan -> sparse and dense depth PNGs",
         "(--lidar L.bin --calib C.txt [--format orfd|kitti] | --cloud C.pcd|C.ply --camera K.yaml)\n"
         "       [--image IMG | --size WxH] --sparse S.png --dense D.png",
         "Projects a LiDAR scan into the camera (spec section 4): keeps points in front of the car\n"
         "(ORFD: p_car.y >= 0; KITTI: x >= 0) and of the camera, pixel = round-half-even(su/s) - 1.\n"
         "Sparse depth: nearest point per pixel. Dense depth: linear interpolation over the Delaunay\n"
         "triangulation of the points' pixels (triangulated on the host, rasterized on the device),\n"
         "0 outside their convex hull. Both written as uint16 PNG of depth * 256 (ORFD convention).\n"
         "ORFD: lidar_data/*.bin (5 floats per point) with its calib/*.txt (cam_K, cam_RT, lidar_R,\n"
         "lidar_T), image 1280x720 unless --size/--image. KITTI: velodyne/*.bin (4 floats per point)\n"
         "with calib/*.txt (P2, R0_rect, Tr_velo_to_cam); the image size is required (--image takes it\n"
         "from the frame's image_2 picture).\n"
         "ROS: --cloud takes a .pcd (ascii, binary, binary_compressed) or .ply (ascii, binary little-endian)\n"
         "cloud (x, y, z; other fields ignored) and --camera a camera_info YAML with a lidar_to_camera\n"
         "block (see README); every point in front of the camera is kept, pixel = round-half-even(su/s).",
         {{"lidar", "L.bin", "LiDAR scan (float32 records)"},
          {"calib", "C.txt", "calibration file of the same frame"},
          {"cloud", "C.pcd|C.ply", "instead of --lidar: a PCD or PLY point cloud"},
          {"camera", "K.yaml", "instead of --calib: ROS camera_info YAML + lidar_to_camera"},
          {"format", "orfd|kitti", "dataset layout of --lidar and --calib (default orfd)"},
          {"image", "IMG", "take the image size from this picture (KITTI image_2/*.png)"},
          {"size", "WxH", "image size (default 1280x720 for ORFD)"},
          {"sparse", "S.png", "output: sparse depth, uint16 PNG of depth * 256", true},
          {"dense", "D.png", "output: dense depth, uint16 PNG of depth * 256", true},
          {"device", "SEL", "Vulkan device: index or name substring (see offnet devices)"},
          {"cpu", nullptr, "run the CPU reference instead of the device"},
          {"quiet", nullptr, "print nothing on success (errors stay)"}},
         run_depth},
        {"normals",
         "dense depth PNG -> SNE surface normals (.npy, .png)",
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
          {"sne", "orfd|roadseg|two-tap",
           "ORFD's published SNE (default), SNE-RoadSeg's (masks Y <= 0), or two-tap gradients"},
          {"device", "SEL", "Vulkan device: index or name substring (see offnet devices)"},
          {"cpu", nullptr, "run the CPU reference instead of the device"},
          {"quiet", nullptr, "print nothing on success (errors stay)"}},
         run_normals},
        {"infer", "freespace masks and pictures for a frame, a sequence or an ORFD split",
         "(--data PATH [--split testing] | --frames LIST | --image I (--depth D | --lidar L) --calib C) --out DIR\n"
         "       [--weights W | --variant ARCH | --model geometric] [--device DEV] [--size 1280x704] [--logits] "
         "[--shard I/N|auto]",
         infer_description(),
         cat({{"data", "PATH", "ORFD root or sequence folder"},
              {"split", "NAME", "split of an ORFD root: training, validation or testing (default)"},
              {"image", "FILE", "one frame: RGB image"},
              {"depth", "FILE", "one frame: dense depth uint16 PNG"},
              {"sparse-depth", "FILE", "one frame: sparse depth uint16 PNG (a sparse-depth model without --lidar)"},
              {"lidar", "FILE", "one frame: LiDAR .bin scan (or .pcd / .ply)"},
              {"calib", "FILE", "one frame: calibration (or a camera_info .yaml)"},
              {"cloud", "C.pcd|C.ply", "one frame: a PCD or PLY point cloud (as --lidar)"},
              {"camera", "K.yaml", "one frame: ROS camera_info YAML + lidar_to_camera (as --calib)"},
              {"out", "DIR", "output folder", true},
              {"weights", "W", "checkpoint of any known model (.pth or .safetensors)"},
              device_flag(),
              {"cpu", nullptr, "run on the CPU reference (as --device cpu)"},
              {"logits", nullptr, "also write <ts>_logits.npy"},
              {"strict", nullptr, "exit 1 when a frame had to be skipped"}},
             cat(selection_flags(), runner_flags())),
         run_infer},
        {"eval", "the paper's five metrics over an ORFD split (published test protocol)",
         "(--data ROOT [--split testing] | --frames LIST | --image I --gt G (--depth D | --lidar L) --calib C)\n"
         "       [--weights W | --variant ARCH | --model geometric]\n"
         "       [--protocol official|full] [--json F] [--shard I/N|auto] [--records F.jsonl | --resume F.jsonl]",
         "Scores every frame of the split exactly as the published test.py (spec section 5): label =\n"
         "blue > 200 of gt_image/<ts>_fillcolor.png, resized to W/4 x H/4 (nearest), label and\n"
         "prediction resized to the original size (nearest), one confusion matrix over the split.\n"
         "--protocol full scores against the full-resolution label instead. Prints accuracy,\n"
         "precision, recall, F-score and IoU beside the model's row of the paper, per-sequence rows, the\n"
         "confusion matrix, frame count and throughput. Frames with a missing or unreadable file are\n"
         "reported and skipped (--strict makes that fatal).\n"
         "Many machines: --shard I/N takes block I (0-based) of N equal blocks of the frames (the same\n"
         "split on every machine); --shard auto takes I and N from a Slurm array task or a Kubernetes\n"
         "indexed job. --records F.jsonl appends one line per frame as it is scored (both protocols'\n"
         "counts, or the skip reason), on disk before the next frame; --resume F.jsonl skips the frames\n"
         "F holds (it must be the same run: model, weights, size, protocol, split, shard) and appends\n"
         "to it. offnet merge sums the shards' reports or records.",
         cat(cat({{"data", "ROOT", "ORFD root or sequence folder"},
                  {"split", "NAME", "training, validation or testing (default)"},
                  {"image", "FILE", "one frame instead: RGB image (with --gt and --depth or --lidar, --calib)"},
                  {"gt", "FILE", "one frame: its ground truth (<ts>_fillcolor.png)"},
                  {"depth", "FILE", "one frame: dense depth uint16 PNG"},
                  {"lidar", "FILE", "one frame: LiDAR .bin scan"},
                  {"calib", "FILE", "one frame: calibration"},
                  {"weights", "W", "checkpoint of any known model"},
                  {"protocol", "official|full", "scoring protocol (default official: the paper's)"},
                  device_flag(),
                  {"cpu", nullptr, "run on the CPU reference (as --device cpu)"},
                  json_flag(),
                  {"strict", nullptr, "a missing or unreadable frame is an error"},
                  {"masks", "DIR", "also write each frame's pictures (as infer) and class/<ts>.png at h/4 x w/4"},
                  {"records", "F.jsonl", "append one JSON line per frame as it is scored (a new file)"},
                  {"resume", "F.jsonl", "skip the frames F records and append to it (created when absent)"}},
                 selection_flags()),
             runner_flags()),
         run_eval},
        {"merge",
         "sum the eval reports or records of a run's shards, print eval's table",
         "A.json|A.jsonl ... [--json OUT] [--partial]",
         "Adds up the confusion matrices of `offnet eval --json` reports or `--records` files of the\n"
         "shards of one run (--shard I/N) and prints the same table as eval. Refuses inputs whose model,\n"
         "weights digest, size, protocol, split, frame count or options differ (naming the field), a\n"
         "shard given twice and a frame recorded twice; a missing shard is an error unless --partial.\n"
         "The merged report has eval's layout and can itself be read by tools that read eval's.",
         {json_flag(), {"partial", nullptr, "merge even when some shards are missing (marked incomplete)"}},
         run_merge,
         Args::kAnyNumber},
        {"demo", "the whole pipeline on the bundled ORFD frames, with timings and GPU-vs-CPU agreement",
         "[--weights W | --variant ARCH] [--out DIR] [--device DEV]",
         "Runs depth -> SNE normals -> freespace on the real ORFD frames in data/orfd-examples with\n"
         "the checkpoint's network when --weights is given, else the geometric baseline, writes the pictures to --out\n"
         "(default demo_out/), and prints per-stage times and how the device's sensor pipeline agrees\n"
         "with the CPU reference.",
         cat({{"weights", "W", "checkpoint of any known model (default: geometric baseline)"},
              {"data", "DIR", "ORFD sequence folder (default: the bundled frames)"},
              {"out", "DIR", "output folder (default demo_out)"},
              vulkan_device_flag()},
             runner_flags()),
         run_demo},
        {"validate",
         "portability check: every stage and op on each device vs the CPU reference, as a report",
         "[--device DEV | --all-devices [--lavapipe-widths 128,256,512]] [--models LIST] [--size WxH] "
         "[--storages S] [--json F] [--html F]\n       offnet validate --compare OLD.json NEW.json [--across-drivers]",
         "Runs every stage of the sensor pipeline (on one ORFD frame) and every op of each network\n"
         "(real weights, seeded random inputs of the op's shape at --size) on the device and on the\n"
         "CPU reference, then the whole network, and prints one row per stage/op: max abs, max rel,\n"
         "NMSE, the share of its tolerance used (margin), the op's device time, and the verdict.\n"
         "Exit code 1 names the failing rows. A network (or the sensor pipeline) that throws on the\n"
         "device, e.g. a binding past its limits, gets one failing \"(did not run)\" row with the\n"
         "error, and the others still run. Without --weights a seeded random b2 checkpoint is\n"
         "used (--variant or --models, --seed).\n"
         "--all-devices runs each Vulkan device (and lavapipe at each --lavapipe-widths width) in a\n"
         "child process, every model of --models (default b2,sne-roadseg,fusenet) at --size (default\n"
         "1280x704, the networks' real shapes), fp32 and fp16 storage where the device has it, and\n"
         "writes one report: --json (schema offnet-portability/1) and --html (one self-contained page:\n"
         "ops by configuration, coloured by margin, failing cells first, sortable).\n"
         "--compare OLD.json NEW.json lists every cell whose verdict changed, whose error grew by\n"
         "more than --error-factor, or whose time moved by more than --time-ratio; it exits 1 on an\n"
         "accuracy regression (a cell that passed and fails, an error grown past the factor to above\n"
         "1% of its tolerance, a cell or configuration that ran before and not now), 2 when the\n"
         "reports cannot be compared. Configurations pair by key (device, width, storage); with\n"
         "--across-drivers, reports of two drivers (lavapipe and SwiftShader) pair by storage alone:\n"
         "every OLD configuration against every NEW one of its storage, and an error that grew\n"
         "within its tolerance is listed, not a regression.",
         {{"weights", "W", "checkpoint (default: seeded random)"},
          {"variant", architecture_placeholder(), "a seeded random checkpoint of this network (default b2)"},
          {"models", "LIST", "seeded random checkpoints of several models, e.g. b2,sne-roadseg,fusenet"},
          {"seed", "N", "seed of the random checkpoints"},
          {"data", "PATH", "ORFD root or sequence folder (default: the bundled frames)"},
          {"split", "NAME", "split of an ORFD root (default testing)"},
          {"size", "WxH", "network size for the op rows (default 320x192; 1280x704 with --all-devices)"},
          {"storages", "S",
           "fp32, fp16, fp32,fp16 or auto (fp16 where the device has it; default fp32, auto with --all-devices)"},
          vulkan_device_flag(),
          {"all-devices", nullptr, "every Vulkan device, each in a child process, into one report"},
          {"lavapipe-widths", "LIST",
           "with --all-devices: lavapipe at each LP_NATIVE_VECTOR_WIDTH of LIST (128,256,512)"},
          {"timeout-s", "S",
           "with --all-devices: a configuration still running after S seconds is killed (default 7200, 0: none)"},
          {"compare", nullptr, "compare two reports (OLD.json NEW.json); exit 1 on an accuracy regression"},
          {"error-factor", "F", "with --compare: error growth that counts (default 10)"},
          {"time-ratio", "R", "with --compare: time change that is listed (default 2)"},
          {"across-drivers", nullptr, "with --compare: pair configurations by storage, not by device key"},
          json_flag(),
          {"html", "FILE", "also write the report as one self-contained HTML page"}},
         run_validate,
         Args::kAnyNumber},  // run_compare counts its reports
    });
    return table;
}

}  // namespace offnet::cli
