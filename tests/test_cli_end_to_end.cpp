// The offnet tool end to end on a synthetic ORFD-layout dataset (scripts/golden/make_synthetic_orfd.py):
// infer and eval agree frame by frame, eval's metrics equal the independent NumPy implementation
// of the published protocol (scripts/golden/orfd_metrics.py) to 1e-9 under both protocols, missing files
// are reported and skipped (fatal with --strict), an empty split is a clear error, and validate
// passes on the device but names the layer when a shader is deliberately perturbed.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "offnet/sensor_io.hpp"
#include "support/cli_run.hpp"
#include "support/golden.hpp"

namespace fs = std::filesystem;
using offnet::test::run_command;

using offnet::test::LoggedCli;
using offnet::test::on_lavapipe;
using offnet::test::read_file;

namespace {

std::string bin_dir() { return std::string(OFFNET_BINARY_DIR) + "/e2e"; }
std::string cli() { return OFFNET_CLI; }

double json_number(const std::string& json, const std::string& key) {
    std::smatch m;
    std::regex re("\"" + key + "\": ([-0-9.eE+]+)");
    if (!std::regex_search(json, m, re)) return -1;
    return std::stod(m[1]);
}

// Synthetic dataset: 2 sequences x 2 testing frames, small images (fast on lavapipe).
const std::string& dataset() {
    static std::string root = [] {
        std::string r = bin_dir() + "/synthetic";
        EXPECT_TRUE(offnet::test::make_folder_once(
            r, std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/golden/make_synthetic_orfd.py --out " +
                   r +
                   " --width 320 --height 180 --splits testing --sequences 2 --frames 2 --seed 3"
                   " --empty-split validation > /dev/null"))
            << "scripts/golden/make_synthetic_orfd.py failed for " << r;
        return r;
    }();
    return root;
}

}  // namespace

TEST(CliEndToEnd, EvalMatchesNumpyProtocolAndInferMasks) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string root = dataset(), out = bin_dir() + "/eval_geo";
    fs::remove_all(out);
    fs::create_directories(out);  // --json's folder must exist (it is checked before any frame)
    for (const char* protocol : {"official", "full"}) {
        SCOPED_TRACE(protocol);
        const std::string json = out + "/" + protocol + ".json", masks = out + "/masks_" + protocol;
        ASSERT_EQ(run_command(cli() + " eval --model geometric --data " + root +
                              " --split testing --size 320x160 --protocol " + protocol + " --json " + json +
                              " --masks " + masks + " > " + out + "_log.txt 2>&1"),
                  0)
            << read_file(out + "_log.txt");
        const std::string ours = read_file(json);
        const std::string theirs_path = out + "/numpy_" + protocol + ".json";
        ASSERT_EQ(run_command(std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR +
                              "/scripts/golden/orfd_metrics.py --pred " + masks + "/class --gt " + root +
                              "/testing --protocol " + protocol + " --json " + theirs_path + " > /dev/null"),
                  0);
        const std::string theirs = read_file(theirs_path);
        for (const char* key : {"accuracy", "precision", "recall", "f_score", "iou"}) {
            double a = json_number(ours, key), b = json_number(theirs, key);
            ASSERT_GE(a, 0) << key << " missing in " << ours;
            ASSERT_GE(b, 0) << key << " missing in " << theirs;
            EXPECT_NEAR(a, b, 1e-9) << key;
        }
        EXPECT_EQ(json_number(ours, "frames"), 4);
        EXPECT_EQ(json_number(ours, "skipped"), 0);
        EXPECT_GT(json_number(ours, "iou"), 0.5) << "geometric baseline should find most of the flat ground";
    }
    // infer writes the same per-frame masks as eval.
    const std::string inf = out + "/infer";
    ASSERT_EQ(run_command(cli() + " infer --model geometric --data " + root + " --split testing --size 320x160 --out " +
                          inf + " > /dev/null 2>&1"),
              0);
    int compared = 0;
    for (const auto& e : fs::recursive_directory_iterator(inf)) {
        const std::string name = e.path().filename().string();
        if (name.size() < 9 || name.substr(name.size() - 9) != "_mask.png") continue;
        EXPECT_EQ(read_file(e.path().string()), read_file(out + "/masks_official/" + name)) << name;
        ++compared;
    }
    EXPECT_EQ(compared, 4);
}

TEST(CliEndToEnd, OffNetWeightsRunThroughInfer) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
    const std::string weights = offnet::test::net_golden("b1", 96, 64, 0) + "/weights.pth";
    const std::string out = bin_dir() + "/infer_offnet";
    fs::remove_all(out);
    ASSERT_EQ(run_command(cli() + " infer --weights " + weights + " --data " + dataset() +
                          " --split testing --size 128x64 --logits --out " + out + " > /dev/null 2>&1"),
              0);
    int logits = 0, overlays = 0;
    for (const auto& e : fs::recursive_directory_iterator(out)) {
        const std::string n = e.path().filename().string();
        logits += n.find("_logits.npy") != std::string::npos;
        overlays += n.find("_overlay.png") != std::string::npos;
    }
    EXPECT_EQ(logits, 4);
    EXPECT_EQ(overlays, 4);
}

TEST(CliEndToEnd, MissingFilesAreSkippedOrFatal) {
    if (!offnet::test::python_torch_available()) OFFNET_GOLDEN_SKIP();
    const std::string root = bin_dir() + "/synthetic_missing";
    fs::remove_all(root);
    ASSERT_EQ(run_command(std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR +
                          "/scripts/golden/make_synthetic_orfd.py --out " + root +
                          " --width 320 --height 180 --splits testing --frames 4 --missing gt_image"
                          " --corrupt dense_depth --seed 4 > /dev/null"),
              0);
    const std::string json = root + "/eval.json", log = root + "/log.txt";
    ASSERT_EQ(run_command(cli() + " eval --model geometric --data " + root + " --size 320x160 --json " + json + " > " +
                          log + " 2>&1"),
              0)
        << read_file(log);
    // Frame 1 lacks its ground truth, frame 2's depth PNG is garbage: both skipped, both named.
    EXPECT_EQ(json_number(read_file(json), "skipped"), 2);
    EXPECT_EQ(json_number(read_file(json), "frames"), 2);
    EXPECT_NE(read_file(log).find("_fillcolor.png"), std::string::npos) << "the skipped frame's missing file is named";
    EXPECT_NE(read_file(log).find("dense_depth"), std::string::npos)
        << "the corrupt depth file is named: " << read_file(log);
    // Progress lines (stderr is not a terminal: one line a frame). A skip adds no processed frame
    // and takes time, so its frames/s can only be at or below the line before it (0.01: the
    // printed rounding), and before any processed frame there is no rate; counting skips as
    // frames made a run of skips claim thousands a second. Here frames 1 and 2 (of 4) are skipped.
    {
        std::istringstream lines(read_file(log));
        const std::regex progress_line(R"(^eval \d+/\d+ \S+( skipped)? \((no frame processed yet|([0-9.]+) frames/s))");
        std::string line;
        double previous = -1;  // the last line's frames/s; -1 while no frame was processed
        int skips_checked = 0;
        for (std::smatch m; std::getline(lines, line);) {
            if (!std::regex_search(line, m, progress_line)) continue;
            const bool no_rate = !m[3].matched;
            if (m[1].matched) {
                ++skips_checked;
                if (previous < 0)
                    EXPECT_TRUE(no_rate) << line;
                else
                    EXPECT_LE(no_rate ? 0.0 : std::stod(m[3]), previous + 0.01) << line;
            } else {
                EXPECT_FALSE(no_rate) << line;
            }
            if (!no_rate) previous = std::stod(m[3]);
        }
        EXPECT_EQ(skips_checked, 2) << read_file(log);
    }
    EXPECT_EQ(run_command(cli() + " eval --strict --model geometric --data " + root + " --size 320x160 > " + log +
                          " 2>&1"),
              1);
    // An empty split is a clear error, not a zero score.
    EXPECT_EQ(run_command(cli() + " eval --model geometric --data " + dataset() + " --split validation > " + log +
                          " 2>&1"),
              1);
    EXPECT_NE(read_file(log).find("validation"), std::string::npos) << read_file(log);
}

TEST(CliEndToEnd, ValidatePassesAndCatchesAPerturbedShader) {
    const std::string log = bin_dir() + "/validate.txt";
    fs::create_directories(bin_dir());
    ASSERT_EQ(run_command(cli() + " validate --variant b1 --size 64x64 > " + log + " 2>&1"), 0) << read_file(log);
    EXPECT_NE(read_file(log).find("network.logits"), std::string::npos);
    EXPECT_NE(read_file(log).find("frame.normals"), std::string::npos);
    EXPECT_EQ(run_command("OFFNET_PERTURB=linear " + cli() + " validate --variant b1 --size 64x64 > " + log + " 2>&1"),
              1);
    const std::string text = read_file(log);
    EXPECT_NE(text.find("FAILED"), std::string::npos) << text;
    EXPECT_NE(text.find("block1.0.attn.q"), std::string::npos) << "the failing layer is named";
}

TEST(CliEndToEnd, BenchPrintsProfileSensorShareAndKernels) {
    fs::create_directories(bin_dir());
    const std::string log = bin_dir() + "/bench.txt", json = bin_dir() + "/bench.json";
    ASSERT_EQ(run_command(cli() + " bench --variant b1 --size 64x64 --rounds 1 --profile --json " + json + " > " + log +
                          " 2>&1"),
              0)
        << read_file(log);
    const std::string text = read_file(log);
    for (const char* want : {"stage1 mlp.fc1", "GFLOP/s", "GB/s", "best GEMM, same device",
                             "sensor pipeline:", "from a 20000-point LiDAR scan"})
        EXPECT_NE(text.find(want), std::string::npos) << want << " missing from:\n" << text;
    const std::string j = read_file(json);
    for (const char* key : {"\"median_ms\"", "\"sensor_dense_ms\"", "\"sensor_lidar_ms\"", "\"stages_ms\""})
        EXPECT_NE(j.find(key), std::string::npos) << key << " missing from " << j;
    EXPECT_EQ(j.find("\"sensor_dense_ms\": -1"), std::string::npos) << "the sensor pipeline was not timed: " << j;
    EXPECT_NE(text.find("GB/s counts each tensor"), std::string::npos) << "--profile prints GB/s and says so";

    // fp16 storage (its parity is tests/test_network.cpp's) and the sensor-only timing.
    ASSERT_EQ(run_command(cli() + " bench --variant b1 --size 64x64 --rounds 1 --no-sensor --fp16-storage --json " +
                          json + " > " + log + " 2>&1"),
              0)
        << read_file(log);
    EXPECT_NE(read_file(log).find(", fp16 storage"), std::string::npos) << read_file(log);
    // Without --profile the stage rows have no GB/s column, and the header names none.
    EXPECT_EQ(read_file(log).find("GB/s"), std::string::npos) << read_file(log);
    EXPECT_NE(read_file(json).find("\"fp16_storage\": true"), std::string::npos) << read_file(json);
    EXPECT_EQ(run_command(cli() + " bench --device cpu --fp16-storage > " + log + " 2>&1"), 2) << read_file(log);
    ASSERT_EQ(run_command(cli() + " bench --sensor-only --size 320x192 --rounds 1 > " + log + " 2>&1"), 0)
        << read_file(log);
    for (const char* want : {"triangulate (host)", "prepare_rgb", "from a 20000-point LiDAR scan"})
        EXPECT_NE(read_file(log).find(want), std::string::npos) << want << " missing from:\n" << read_file(log);

    ASSERT_EQ(run_command(cli() + " bench --ops --op layernorm --rounds 1 > " + log + " 2>&1"), 0) << read_file(log);
    EXPECT_NE(read_file(log).find("layernorm 64"), std::string::npos) << read_file(log);
    EXPECT_NE(read_file(log).find("GB/s"), std::string::npos) << read_file(log);
    // The tuning probes run only when --op names them.
    ASSERT_EQ(run_command(cli() + " bench --ops --op 'attention N=56320' --rounds 1 > " + log + " 2>&1"), 0)
        << read_file(log);
    EXPECT_NE(read_file(log).find("  attention N=56320"), std::string::npos) << read_file(log);
    EXPECT_EQ(read_file(log).find("probe"), std::string::npos) << read_file(log);
    EXPECT_EQ(run_command(cli() + " bench --ops --op no-such-kernel > " + log + " 2>&1"), 2);
    EXPECT_NE(read_file(log).find("matches none of the kernels"), std::string::npos) << read_file(log);
    // The GEMM formulation probes: fma (the default) and mul+add everywhere, the subgroup
    // broadcast of A on lavapipe (run there whatever device the suite runs on).
    ASSERT_EQ(run_command(on_lavapipe() + " " + cli() +
                          " bench --ops --op 'probe stage4 fc1 880x512x2048 16x4' --rounds 1 > " + log + " 2>&1"),
              0)
        << read_file(log);
    // The CPU decides lavapipe's speed: the model name and, where /proc/cpuinfo has them, the
    // family, model and SIMD flags are printed (x86 here: "avx" is among them).
    EXPECT_NE(read_file(log).find("  CPU: "), std::string::npos) << read_file(log);
    if (read_file("/proc/cpuinfo").find(" avx2") != std::string::npos) {
        EXPECT_NE(read_file(log).find("avx2"), std::string::npos) << read_file(log);
    }
    for (const char* want : {"16x4 fma ", "16x4 mul-add ", "16x4 subgroup-a "})
        EXPECT_NE(read_file(log).find(want), std::string::npos) << want << " missing from:\n" << read_file(log);
    EXPECT_EQ(run_command("OFFNET_GEMM_FORMULATION=bogus " + cli() + " bench --ops --op layernorm > " + log + " 2>&1"),
              2);
    EXPECT_NE(read_file(log).find("expected mul-add or subgroup-a"), std::string::npos) << read_file(log);
}

// lavapipe at a width wider than the CPU's float registers (512 on AVX2) runs every kernel on
// split vectors: `devices` says so on such a CPU, and never at 128 (narrower than any x86's).
// First on this machine's CPU, then on fake ones (AVX2, AVX-512, SSE only, Arm) read from
// OFFNET_CPUINFO, so each case is checked whatever CPU the suite runs on.
TEST(CliEndToEnd, DevicesNoteALavapipeWidthWiderThanTheCpuRegisters) {
    const std::string cpuinfo = read_file("/proc/cpuinfo");
    const bool x86_flags = cpuinfo.find("\nflags") != std::string::npos;
    const bool avx512 = cpuinfo.find(" avx512f") != std::string::npos;
    const bool avx = cpuinfo.find(" avx") != std::string::npos;
    fs::create_directories(bin_dir());
    const std::string log = bin_dir() + "/devices_width.txt";
    for (const int width : {128, 512}) {
        ASSERT_EQ(run_command(on_lavapipe() + " LP_NATIVE_VECTOR_WIDTH=" + std::to_string(width) + " " + cli() +
                              " devices > " + log + " 2>&1"),
                  0)
            << read_file(log);
        const std::string out = read_file(log);
        ASSERT_NE(out.find("llvmpipe"), std::string::npos) << out;
        const bool want_note = width == 512 && x86_flags && !avx512;
        EXPECT_EQ(out.find("note: lavapipe runs 16 lanes (512 bits)") != std::string::npos, want_note)
            << "width " << width << ":\n"
            << out;
        if (want_note) {
            const std::string faster = "LP_NATIVE_VECTOR_WIDTH=" + std::string(avx ? "256" : "128");
            EXPECT_NE(out.find(faster), std::string::npos) << out;
        }
    }
    // Other CPUs than this one, through OFFNET_CPUINFO (a file read in place of /proc/cpuinfo):
    // which lavapipe widths get the note, and which width it names as faster.
    struct FakeCpu {
        const char* name;
        const char* flags_line;  // its x86 "flags" line, or for Arm a "Features" line instead
        int noted_from;          // the narrowest lavapipe width with a note (0: none)
        const char* faster;
    };
    const FakeCpu cpus[] = {{"avx2", "flags\t\t: fpu sse sse2 avx avx2 fma\n", 512, "LP_NATIVE_VECTOR_WIDTH=256"},
                            {"avx512", "flags\t\t: fpu sse sse2 avx avx2 fma avx512f avx512bw\n", 0, ""},
                            {"sse", "flags\t\t: fpu sse sse2 sse4_2\n", 256, "LP_NATIVE_VECTOR_WIDTH=128"},
                            {"arm", "Features\t: fp asimd\n", 0, ""}};
    for (const FakeCpu& cpu : cpus) {
        const std::string fake = bin_dir() + "/cpuinfo_" + cpu.name;
        std::ofstream(fake) << "processor\t: 0\nmodel name\t: Fake " << cpu.name << " CPU\n" << cpu.flags_line << "\n";
        for (const int width : {128, 256, 512}) {
            ASSERT_EQ(run_command(on_lavapipe() + " OFFNET_CPUINFO=" + fake + " LP_NATIVE_VECTOR_WIDTH=" +
                                  std::to_string(width) + " " + cli() + " devices > " + log + " 2>&1"),
                      0)
                << read_file(log);
            const std::string out = read_file(log);
            const bool want_note = cpu.noted_from != 0 && width >= cpu.noted_from;
            EXPECT_EQ(out.find("note: lavapipe runs") != std::string::npos, want_note)
                << cpu.name << " at width " << width << ":\n"
                << out;
            if (want_note) {
                EXPECT_NE(out.find(cpu.faster), std::string::npos) << cpu.name << ":\n" << out;
            }
        }
    }
}

// --version names the commit the tool was built from: read at build time, not at configure time
// (a build after a commit used to keep the configure-time revision). The tree the suite runs in is
// the one just built (CI: clone, build, test); outside a git checkout both sides say "unknown".
// It fails, rightly, when the tests run after a commit or an edit that was not built.
TEST(CliEndToEnd, VersionNamesTheRevisionItWasBuiltFrom) {
    fs::create_directories(bin_dir());
    const std::string git = bin_dir() + "/git_describe.txt", version = bin_dir() + "/version.txt";
    std::string want = "unknown";
    if (fs::exists(std::string(OFFNET_SOURCE_DIR) + "/.git") &&
        run_command("git -C " + std::string(OFFNET_SOURCE_DIR) + " describe --always --dirty --abbrev=12 > " + git +
                    " 2>/dev/null") == 0) {
        want = read_file(git);
        want.erase(want.find_last_not_of("\n") + 1);
    }
    ASSERT_EQ(run_command(cli() + " --version > " + version + " 2>&1"), 0) << read_file(version);
    EXPECT_NE(read_file(version).find("(git " + want + ")"), std::string::npos)
        << "git describe: " << want << "\n--version: " << read_file(version);
}

TEST(CliEndToEnd, UsageErrorsExitTwo) {
    EXPECT_EQ(run_command(cli() + " eval --bogus > /dev/null 2>&1"), 2);
    EXPECT_EQ(run_command(cli() + " nosuchcommand > /dev/null 2>&1"), 2);
    EXPECT_EQ(run_command(cli() + " bench --size 100x7x > /dev/null 2>&1"), 2);
    EXPECT_EQ(run_command(cli() + " net --rgb a.npy > /dev/null 2>&1"), 2) << "missing required flags";
    EXPECT_EQ(run_command(cli() + " net --weights /nonexistent.pth --rgb a --sn b --out c > /dev/null 2>&1"), 1);
    EXPECT_EQ(run_command(cli() + " devices --device nope > /dev/null 2>&1"), 2) << "devices takes no --device";
    EXPECT_EQ(run_command(cli() + " validate --device no-such-gpu > /dev/null 2>&1"), 2) << "unknown device";
    EXPECT_EQ(run_command(cli() + " bench --device 42 > /dev/null 2>&1"), 2) << "unknown device index";
    // demo and validate compare the device with the CPU reference: --device cpu is refused, and
    // their --help does not offer it.
    for (const char* c : {"demo", "validate"}) {
        EXPECT_EQ(run_command(cli() + " " + c + " --device cpu > /dev/null 2>&1"), 2) << c;
        EXPECT_NE(run_command(cli() + " " + c + " --help | grep -q 'or cpu'"), 0) << c << " --help offers --device cpu";
    }
    EXPECT_EQ(run_command(cli() + " --help > /dev/null 2>&1"), 0);
    EXPECT_EQ(run_command(cli() + " --version | grep -q '^offnet [0-9]*\\.[0-9]*\\.[0-9]* (git '"), 0);
    for (const char* c : {"devices", "net", "convert", "bench", "depth", "normals", "infer", "eval", "merge", "demo",
                          "validate", "random-weights"}) {
        EXPECT_EQ(run_command(cli() + " " + c + " --help > /dev/null 2>&1"), 0) << c;
        // One CLI style: every subcommand takes --quiet and --verbose, not both at once.
        EXPECT_EQ(run_command(cli() + " " + c + " --help | grep -q -- '--quiet' && " + cli() + " " + c +
                              " --help | grep -q -- '--verbose'"),
                  0)
            << c;
        EXPECT_EQ(run_command(cli() + " " + c + " --quiet --verbose > /dev/null 2>&1"), 2) << c;
    }
}

// The command line takes nothing it would then ignore: a typo, a stray word, a value given to a
// switch, an unknown short flag, or a flag the chosen model does not read is exit 2 with the
// likeliest intent named; -q and -v are --quiet and --verbose.
TEST(CliEndToEnd, StrictCommandLineNamesTheLikelyIntent) {
    fs::create_directories(bin_dir());
    const LoggedCli tool(bin_dir() + "/strict.txt");
    const std::string frame = " --data " + dataset() + " --shard 0/4 --size 64x64 --out " + bin_dir() + "/strict_out";

    EXPECT_EQ(tool.run("infr"), 2);
    EXPECT_TRUE(tool.says("did you mean 'infer'?")) << tool.output();
    EXPECT_EQ(tool.run("infer --wieghts w.pth" + frame), 2);
    EXPECT_TRUE(tool.says("unknown flag --wieghts for 'infer' (did you mean --weights?)")) << tool.output();
    EXPECT_EQ(tool.run("infer weights w.pth" + frame), 2);
    EXPECT_TRUE(tool.says("unexpected argument 'weights' (did you mean --weights?)")) << tool.output();
    EXPECT_EQ(tool.run("infer --model geometric --logits yes" + frame), 2);
    EXPECT_TRUE(tool.says("--logits is a switch and takes no value")) << tool.output();
    EXPECT_EQ(tool.run("infer --model geometric stray" + frame), 2);
    EXPECT_TRUE(tool.says("unexpected argument 'stray'")) << tool.output();
    EXPECT_EQ(tool.run("infer -x --model geometric" + frame), 2);
    EXPECT_TRUE(tool.says("unknown flag -x")) << tool.output();
    EXPECT_EQ(tool.run("convert a.pth b.safetensors c"), 2) << "convert takes two arguments";
    EXPECT_EQ(tool.run("infer --model geometrc" + frame), 2);
    EXPECT_TRUE(tool.says("did you mean geometric?")) << tool.output();

    // Flags of the other kind of model.
    EXPECT_EQ(tool.run("infer --model geometric --weights w.pth" + frame), 2);
    EXPECT_TRUE(tool.says("--weights does not apply to --model geometric")) << tool.output();
    EXPECT_EQ(tool.run("eval --model geometric --depth-input dense --data " + dataset()), 2);
    EXPECT_TRUE(tool.says("--depth-input does not apply to --model geometric")) << tool.output();
    // A flag the checkpoint's model cannot take: refused before any output folder is made.
    const std::string unmade = bin_dir() + "/depth_input_out";
    std::filesystem::remove_all(unmade);
    EXPECT_EQ(tool.run("infer --variant b1 --depth-input sparse --data " + dataset() + " --size 64x64 --out " + unmade),
              2);
    EXPECT_TRUE(tool.says("takes normals, not a depth input: --depth-input does not apply")) << tool.output();
    EXPECT_FALSE(std::filesystem::exists(unmade)) << "the refused run left its --out folder";
    EXPECT_EQ(tool.run("infer --variant b1 --max-angle 10" + frame), 2);
    EXPECT_TRUE(tool.says("--max-angle applies to --model geometric only")) << tool.output();
    EXPECT_EQ(tool.run("infer --variant b1 --weights w.pth" + frame), 2);
    EXPECT_TRUE(tool.says("--weights and --variant exclude each other")) << tool.output();
    EXPECT_EQ(tool.run("infer" + frame), 2);
    EXPECT_TRUE(tool.says("or --variant ARCH for random weights")) << tool.output();

    // --cpu, as depth and normals take it, is --device cpu in infer and eval too.
    EXPECT_EQ(tool.run("infer --cpu --model geometric" + frame), 0) << tool.output();
    EXPECT_TRUE(tool.says("(geometric baseline, CPU reference)")) << tool.output();
    EXPECT_EQ(tool.run("infer --cpu --device 0 --model geometric" + frame), 2) << tool.output();
    EXPECT_TRUE(tool.says("--cpu runs the CPU reference: not with --device 0")) << tool.output();

    // -q is --quiet: the geometric baseline runs and says nothing on stderr.
    EXPECT_EQ(run_command(cli() + " infer -q --model geometric" + frame + " > /dev/null 2> " + tool.log()), 0)
        << tool.output();
    EXPECT_EQ(tool.output(), "");
    // --variant: random weights, with a note that their masks mean nothing.
    EXPECT_EQ(tool.run("infer -v --variant b1 --seed 4" + frame), 0) << tool.output();
    EXPECT_TRUE(tool.says("random weights (offnet-b1, seed 4): the masks they make mean nothing")) << tool.output();
    EXPECT_TRUE(fs::exists(bin_dir() + "/strict_out")) << tool.output();
}

// Every environment variable the tool reads is parsed strictly: lavapipe's own
// LP_NATIVE_VECTOR_WIDTH before the driver sees it (7 crashed inside Mesa), the kernel tuning
// switches as the exact values the shaders are built for, and OFFNET_CPUINFO as a regular file of
// a bounded size (a FIFO blocked forever, /dev/zero read without end).
TEST(CliEndToEnd, EnvironmentIsParsedStrictly) {
    fs::create_directories(bin_dir());
    const LoggedCli tool(bin_dir() + "/env.txt");
    auto run = [&](const std::string& env, const std::string& args) { return tool.run(args, env + " timeout 60"); };
    for (const char* width : {"7", "-256", "256x", "1024"}) {
        EXPECT_EQ(run(std::string("LP_NATIVE_VECTOR_WIDTH=") + width, "devices"), 2) << width << tool.output();
        EXPECT_TRUE(tool.says("expected 128, 256 or 512")) << tool.output();
    }
    EXPECT_EQ(run("OFFNET_LINEAR_BLOCK=-16x4", "bench --ops --rounds 1"), 2) << tool.output();
    EXPECT_TRUE(tool.says("OFFNET_LINEAR_BLOCK='-16x4': expected a ROWSxCOL4 block")) << tool.output();
    EXPECT_EQ(run("OFFNET_ATTENTION_QUERIES=5", "bench --ops --rounds 1"), 2) << tool.output();
    EXPECT_TRUE(tool.says("expected 1, 4, 8 or 16")) << tool.output();
    for (const char* grace : {"0", "3601", "1.5", "-2", "99999999999"}) {
        EXPECT_EQ(run(std::string("OFFNET_STOP_GRACE_S=") + grace, "devices"), 2) << grace << tool.output();
        EXPECT_TRUE(tool.says("expected whole seconds from 1 to 3600")) << tool.output();
    }
    const std::string fifo = bin_dir() + "/cpuinfo.fifo";
    fs::remove(fifo);
    ASSERT_EQ(run_command("mkfifo " + fifo), 0);
    for (const std::string& path : {fifo, std::string("/dev/zero")}) {
        EXPECT_EQ(run("OFFNET_CPUINFO=" + path, "devices"), 1) << path << tool.output();
        EXPECT_TRUE(tool.says("is not a regular file")) << tool.output();
    }
    const std::string big = bin_dir() + "/cpuinfo_big.txt";
    std::ofstream(big) << std::string((1 << 20) + 1, 'x');
    EXPECT_EQ(run("OFFNET_CPUINFO=" + big, "devices"), 1) << tool.output();
    EXPECT_TRUE(tool.says("more than the 1 MiB")) << tool.output();
}

// Long work says what it is doing before it is done: loading or making the weights, recording the
// network (pipeline builds), and the first frame, each on stderr. In a log each is a plain line;
// on a terminal (a pty, from util-linux's script) the end of a step overwrites its start, and the
// frame bar is one live line.
TEST(CliEndToEnd, ProgressBeforeTheFirstFrameInALogAndOnATerminal) {
    fs::create_directories(bin_dir());
    const std::string args =
        " infer --variant b1 --data " + dataset() + " --shard 0/4 --size 64x64 --out " + bin_dir() + "/progress_out";
    const std::string log = bin_dir() + "/progress.txt";
    ASSERT_EQ(run_command(cli() + args + " > /dev/null 2> " + log), 0) << read_file(log);
    const std::string plain = read_file(log);
    for (const std::string& line :
         {std::string("making random weights for offnet-b1 ...\n"),
          std::string("making random weights for offnet-b1: "), std::string("recording OFF-Net (MiT-b1) at 64x64 on "),
          std::string("(builds its pipelines) ...\n"),
          std::string("infer 0/1: the first frame (it includes the driver's kernel compiles) ...\n")})
        EXPECT_NE(plain.find(line), std::string::npos) << "missing: " << line << "\n" << plain;
    EXPECT_EQ(plain.find('\r'), std::string::npos) << "a log gets plain lines";
    EXPECT_LT(plain.find("recording OFF-Net"), plain.find("infer 0/1")) << plain;

    const std::string typescript = bin_dir() + "/progress.tty";
    ASSERT_EQ(run_command("script -q -e -c '" + cli() + args + "' " + typescript + " > /dev/null"), 0)
        << read_file(typescript);
    const std::string tty = read_file(typescript);
    EXPECT_NE(tty.find("(builds its pipelines) ...\rrecording OFF-Net (MiT-b1) at 64x64"), std::string::npos)
        << "the end of a step overwrites its start:\n"
        << tty;
    EXPECT_NE(tty.find("\r\033[Kinfer [##############################] 1/1"), std::string::npos)
        << "the frame bar is a live line:\n"
        << tty;
}

// demo's "N% freespace" per frame is the share of the mask it writes (at the image's size), not
// of the network's smaller output: the two differed by a tenth of a percent (45.0% vs 44.9%).
TEST(CliEndToEnd, DemoFreespaceShareIsThatOfTheWrittenMask) {
    const std::string out = bin_dir() + "/demo_out", log = bin_dir() + "/demo.txt";
    fs::remove_all(out);
    fs::create_directories(bin_dir());
    ASSERT_EQ(run_command(cli() + " demo --out " + out + " > " + log + " 2>&1"), 0) << read_file(log);
    const std::string text = read_file(log);
    const std::regex line("  ([0-9]+): ([0-9.]+)% freespace");
    int frames = 0;
    for (auto it = std::sregex_iterator(text.begin(), text.end(), line); it != std::sregex_iterator(); ++it) {
        const std::string ts = (*it)[1];
        const offnet::ImageU8 mask = offnet::read_image_u8(out + "/" + ts + "_mask.png");
        ASSERT_EQ(mask.channels, 1);
        const double share =
            100.0 * double(std::count(mask.data.begin(), mask.data.end(), uint8_t(255))) / double(mask.data.size());
        char want[16];
        std::snprintf(want, sizeof want, "%.1f", share);
        EXPECT_EQ((*it)[2].str(), want) << ts;
        ++frames;
    }
    EXPECT_EQ(frames, 6) << text;
}
