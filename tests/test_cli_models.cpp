// Every model through the same subcommands and the frame pipeline: `offnet net` with the input
// flag the model takes (and a usage error naming the right flag otherwise), the runner giving a
// depth model the depth it asks for (FuseNet: sparse by default), infer/eval/bench/validate on
// SNE-RoadSeg and FuseNet, and eval printing each model's paper row. Small sizes (lavapipe).
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/freespace.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "support/cli_run.hpp"
#include "support/compare.hpp"
#include "support/golden.hpp"

namespace fs = std::filesystem;
using namespace offnet;
using offnet::test::run_command;

using offnet::test::read_file;
using offnet::test::cli;

namespace {

std::string dir() { return std::string(OFFNET_BINARY_DIR) + "/cli_models"; }

// Runs the CLI, output to `log`; returns the exit status.
// A seeded random checkpoint of `arch` as safetensors (made once per test binary run).
std::string weights(const std::string& arch) {
    const std::string path = dir() + "/" + arch + ".safetensors";
    const test::FolderLock lock(path);  // the CliModels tests run at once under ctest -j
    if (!fs::exists(path)) {
        fs::create_directories(dir());
        save_safetensors(path, random_model_state(arch, 7));
    }
    return path;
}

// Synthetic ORFD-layout frames with dense and sparse depth, LiDAR, ground truth.
const std::string& dataset() {
    static const std::string root = [] {
        const std::string r = dir() + "/synthetic";
        EXPECT_TRUE(offnet::test::make_folder_once(
            r, std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/golden/make_synthetic_orfd.py --out " +
                   r +
                   " --width 160 --height 96 --splits testing --sequences 1 --frames 2 --seed 5"
                   " > /dev/null"))
            << "scripts/golden/make_synthetic_orfd.py failed for " << r;
        return r;
    }();
    return root;
}

}  // namespace

// The help texts list what the registry says of each model, not a hand-kept copy: infer's and
// net's size rule ("multiples of 32 (16 for fusenet)") gives every model its own multiple, net's
// help names each model's input flag, --variant lists every short name, and a misspelt model name
// is a usage error that names the nearest one.
TEST(CliModels, HelpIsTheRegistrys) {
    fs::create_directories(dir());
    const std::string log = dir() + "/help.txt";
    for (const char* sub : {"infer", "net"}) {
        ASSERT_EQ(cli(std::string(sub) + " --help", log), 0) << read_file(log);
        const std::string help = read_file(log);
        std::smatch rule;
        ASSERT_TRUE(std::regex_search(help, rule, std::regex(R"(multiples of ([0-9]+)(?: \(([^)]*)\))?)"))) << help;
        std::map<std::string, int> stated;  // short name -> the multiple the help gives it
        const std::string others = rule[2];
        const std::regex part(R"(([0-9]+) for ([a-z0-9, -]+))");
        for (auto it = std::sregex_iterator(others.begin(), others.end(), part); it != std::sregex_iterator(); ++it) {
            std::stringstream names((*it)[2].str());
            for (std::string n; std::getline(names >> std::ws, n, ',');) stated[n] = std::stoi((*it)[1]);
        }
        for (const std::string& a : known_architectures()) {
            const ModelInfo m = architecture_info(a);
            const int said = stated.count(m.short_name) ? stated[m.short_name] : std::stoi(rule[1]);
            EXPECT_EQ(said, m.size_multiple) << sub << " --help, " << m.short_name << ":\n" << help;
            if (std::string(sub) == "net") {
                EXPECT_NE(help.find("  " + m.short_name + ": " + m.name + ", takes " + m.second_input_flag()),
                          std::string::npos)
                    << m.short_name << ":\n"
                    << help;
            }
        }
    }
    // net's --sn and --depth lines name exactly the models that take that input.
    ASSERT_EQ(cli("net --help", log), 0);
    const std::string net_help = read_file(log);
    const auto flag_line = [&](const std::string& flag) {
        std::smatch found;
        return std::regex_search(net_help, found, std::regex("\\n +" + flag + " FILE [^\\n]*")) ? found[0].str()
                                                                                                : std::string();
    };
    for (const std::string& a : known_architectures()) {
        const ModelInfo m = architecture_info(a);
        const std::regex named("[(, ]" + m.short_name + "[,)]");
        for (const std::string flag : {"--sn", "--depth"}) {
            const std::string line = flag_line(flag);
            ASSERT_FALSE(line.empty()) << flag << ":\n" << net_help;
            EXPECT_EQ(std::regex_search(line, named), flag == m.second_input_flag()) << m.short_name << ": " << line;
        }
    }
    std::string variants;
    for (const std::string& a : known_architectures())
        variants += (variants.empty() ? "" : "|") + architecture_info(a).short_name;
    ASSERT_EQ(cli("infer --help", log), 0);
    const std::string infer_help = read_file(log);
    const size_t at = infer_help.find("--variant " + variants);
    ASSERT_NE(at, std::string::npos) << variants << infer_help;
    EXPECT_TRUE(std::isspace(static_cast<unsigned char>(infer_help[at + 10 + variants.size()]))) << infer_help;
    EXPECT_EQ(cli("random-weights --model fusnet --out " + dir() + "/never.pth", log), 2) << read_file(log);
    EXPECT_NE(read_file(log).find("did you mean 'fusenet'?"), std::string::npos) << read_file(log);
    EXPECT_FALSE(fs::exists(dir() + "/never.pth"));
}

TEST(CliModels, NetTakesTheInputTheModelNeeds) {
    fs::create_directories(dir());
    const std::string rgb = dir() + "/rgb.npy", depth = dir() + "/depth.npy", sn = dir() + "/sn.npy";
    save_npy(rgb, random_tensor({1, 3, 32, 64}, 1, 0.0f, 1.0f));
    save_npy(depth, random_tensor({1, 1, 32, 64}, 2, 0.0f, 0.3f));
    save_npy(sn, random_tensor({1, 3, 32, 64}, 3, -1.0f, 1.0f));
    const std::string w = weights("fusenet"), log = dir() + "/net.log", out = dir() + "/logits.npy";
    ASSERT_EQ(cli("net --weights " + w + " --rgb " + rgb + " --depth " + depth + " --out " + out, log), 0)
        << read_file(log);
    // The device's logits against the CPU reference in this process (the parity tests' bar).
    const StateDict st = load_checkpoint(w);
    const Tensor want = load_cpu_model(st)->forward(load_npy(rgb), load_npy(depth));
    EXPECT_CLOSE(load_npy(out), want, offnet::tolerances::kCnnLogits);
    // Normals to a depth model: a usage error (exit 2) naming the flag it needs.
    EXPECT_EQ(cli("net --weights " + w + " --rgb " + rgb + " --sn " + sn + " --out " + out, log), 2);
    EXPECT_NE(read_file(log).find("--depth"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("net --weights " + weights("sne-roadseg") + " --rgb " + rgb + " --depth " + depth + " --out " + out,
                  log),
              2);
    EXPECT_NE(read_file(log).find("give --sn"), std::string::npos) << read_file(log);
    // A size FuseNet cannot take (multiples of 16): exit 1 with the rule.
    save_npy(rgb, Tensor({1, 3, 40, 64}));
    save_npy(depth, Tensor({1, 1, 40, 64}));
    EXPECT_EQ(cli("net --weights " + w + " --rgb " + rgb + " --depth " + depth + " --out " + out, log), 1);
    EXPECT_NE(read_file(log).find("multiple of 16"), std::string::npos) << read_file(log);
}

// A --size that some model takes but this one does not: a usage error (exit 2) with this model's
// own rule, from its checkpoint's entries or --variant's row, and no output folder made.
TEST(CliModels, SizeErrorsGiveTheModelsOwnRule) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string log = dir() + "/size_rule.log", out = dir() + "/size_rule_out";
    struct Case {
        std::string model;  // --weights W or --variant V
        const char* size;
        const char* rule;
    };
    const std::vector<Case> cases = {
        {"--weights " + weights("sne-roadseg"), "48x48", "not a multiple of 32 in both dimensions (SNE-RoadSeg"},
        {"--variant fusenet", "40x48", "not a multiple of 16 in both dimensions (FuseNet"},
        {"--weights " + weights("fusenet"), "16x16", "FuseNet needs at least 32x32"},
    };
    for (const Case& c : cases) {
        fs::remove_all(out);
        EXPECT_EQ(cli("infer " + c.model + " --data " + dataset() + " --size " + c.size + " --out " + out, log), 2)
            << c.model << "\n"
            << read_file(log);
        EXPECT_NE(read_file(log).find(std::string("--size: network size ") + c.size), std::string::npos)
            << read_file(log);
        EXPECT_NE(read_file(log).find(c.rule), std::string::npos) << c.model << "\n" << read_file(log);
        EXPECT_FALSE(fs::exists(out)) << c.model;
    }
    // bench takes the same rule, before the random weights are made.
    EXPECT_EQ(cli("bench --variant sne-roadseg --size 48x48 --rounds 1 --no-sensor", log), 2) << read_file(log);
    EXPECT_NE(read_file(log).find("not a multiple of 32 in both dimensions (SNE-RoadSeg"), std::string::npos)
        << read_file(log);
    EXPECT_EQ(read_file(log).find("making random weights"), std::string::npos) << read_file(log);
}

TEST(CliModels, RunnerGivesFuseNetTheSparseDepth) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string seq = dataset() + "/testing";
    std::string seq_dir;
    for (const auto& e : fs::directory_iterator(seq)) seq_dir = e.path().string();
    std::string ts;
    for (const auto& e : fs::directory_iterator(seq_dir + "/image_data")) ts = e.path().stem().string();
    FrameFiles files{ts,
                     seq_dir + "/image_data/" + ts + ".png",
                     seq_dir + "/dense_depth/" + ts + ".png",
                     "",
                     seq_dir + "/calib/" + ts + ".txt",
                     "",
                     seq_dir + "/sparse_depth/" + ts + ".png"};
    const StateDict st = load_checkpoint(weights("fusenet"));
    RunnerOptions opt;
    opt.net_width = 64;
    opt.net_height = 32;
    FreespaceRunner runner(nullptr, &st, opt);  // CPU reference end to end
    ASSERT_TRUE(runner.wants_sparse_depth());
    const Tensor got = runner.run(files).logits;
    // What the published loader gives it: the sparse PNG / 65535, resized bilinearly.
    const ImageU8 img = read_rgb(files.image);
    const Tensor rgb = prepare_rgb(img, 64, 32);
    const Tensor sparse = depth_network_input(read_depth_png(files.sparse, 256.0f), 256.0f, 64, 32);
    const Tensor dense = depth_network_input(read_depth_png(files.depth, 256.0f), 256.0f, 64, 32);
    const auto model = load_cpu_model(st);
    EXPECT_CLOSE(got, model->forward(rgb, sparse), offnet::tolerances::kExact);
    opt.depth_input = DepthInput::Dense;
    FreespaceRunner dense_runner(nullptr, &st, opt);
    const Tensor got_dense = dense_runner.run(files).logits;
    EXPECT_CLOSE(got_dense, model->forward(rgb, dense), offnet::tolerances::kExact);
    EXPECT_FALSE(test::compare(got_dense, got, {1e-6, 0, 0}).passed({1e-6, 0, 0})) << "sparse and dense gave the same";
    // No sparse file and no scan: a clear error naming the choice.
    files.sparse.clear();
    FreespaceRunner again(nullptr, &st, RunnerOptions{false, false, 64, 32});
    try {
        again.run(files);
        FAIL();
    } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find("--depth-input dense"), std::string::npos) << e.what();
    }
    // --depth-input with a normals model is an error.
    RunnerOptions sne_opt{false, false, 64, 32};
    sne_opt.depth_input = DepthInput::Sparse;
    const StateDict sne = load_checkpoint(weights("sne-roadseg"));
    EXPECT_THROW(FreespaceRunner(nullptr, &sne, sne_opt), Error);
}

TEST(CliModels, InferEvalBenchValidateRunEveryModel) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string log = dir() + "/run.log";
    struct Case {
        const char* arch;
        const char* size;
        const char* paper;  // the start of the model's paper row, or nullptr
        const char* name;   // ModelInfo::name, which infer's summary line names
    };
    for (const Case& c : {Case{"fusenet", "64x48", "paper FuseNet", "(FuseNet, "},
                          Case{"sne-roadseg", "64x64", "paper SNE-RoadSeg", "(SNE-RoadSeg, "}}) {
        SCOPED_TRACE(c.arch);
        const std::string w = weights(c.arch), out = dir() + "/infer_" + c.arch;
        fs::remove_all(out);
        ASSERT_EQ(cli("infer --weights " + w + " --data " + dataset() + " --size " + c.size + " --out " + out, log), 0)
            << read_file(log);
        EXPECT_NE(read_file(log).find(c.name), std::string::npos) << read_file(log);
        EXPECT_EQ(read_file(log).find("OFF-Net"), std::string::npos) << read_file(log);
        size_t masks = 0;
        for (const auto& e : fs::recursive_directory_iterator(out))
            masks += e.path().string().find("_mask.png") != std::string::npos;
        EXPECT_EQ(masks, 2u);
        const std::string json = dir() + "/eval_" + std::string(c.arch) + ".json";
        ASSERT_EQ(cli("eval --weights " + w + " --data " + dataset() + " --size " + c.size + " --json " + json, log), 0)
            << read_file(log);
        EXPECT_NE(read_file(log).find(c.paper), std::string::npos) << read_file(log);
        EXPECT_NE(read_file(json).find(std::string("\"model\": \"") + c.arch), std::string::npos) << read_file(json);
        ASSERT_EQ(cli(std::string("bench --variant ") + c.arch + " --size " + c.size +
                          " --rounds 1 --no-sensor --profile",
                      log),
                  0)
            << read_file(log);
        const std::string bench = read_file(log);
        EXPECT_NE(bench.find(c.arch == std::string("fusenet") ? "44166146" : "201324806"), std::string::npos) << bench;
        EXPECT_NE(bench.find("GFLOP per frame"), std::string::npos) << bench;
        // Their Winograd convs execute fewer FLOPs than the direct count: both rates are printed.
        EXPECT_NE(bench.find("executed work:"), std::string::npos) << bench;
        EXPECT_NE(bench.find(" executed) "), std::string::npos) << bench;
        EXPECT_NE(bench.find("device memory"), std::string::npos) << bench;
    }
    // validate: a row per conv layer and the whole network, all within their tolerances.
    const std::string vjson = dir() + "/validate_fusenet.json";
    ASSERT_EQ(cli("validate --variant fusenet --size 64x32 --json " + vjson, log), 0) << read_file(log);
    const std::string v = read_file(log);
    EXPECT_NE(v.find("CBR5_RGB_DEC.0 (unpool"), std::string::npos) << v;
    EXPECT_NE(v.find("CBR1_RGB_DEC.3 (no BN)"), std::string::npos) << v;
    EXPECT_NE(v.find("network.logits"), std::string::npos) << v;
    // Each of the five RGB encoder blocks ends in the streams' mean fusion, checked in its own row
    // (the conv's epilogue against the literal conv -> BN -> ReLU -> (+ depth) / 2).
    size_t mean_rows = 0;
    for (size_t at = v.find(", mean fusion)"); at != std::string::npos; at = v.find(", mean fusion)", at + 1))
        ++mean_rows;
    EXPECT_EQ(mean_rows, 5u) << v;
}

// eval names each ablation variant's own row of the paper (spec section 7) beside the figures it
// measured, from random weights (--variant): the row of the registry, not b2's.
TEST(CliModels, EvalPrintsTheAblationVariantsPaperRows) {
    if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3 with numpy/cv2 missing";
    const std::string log = dir() + "/eval_ablation.log";
    for (const std::string& v : ablation_variants()) {
        SCOPED_TRACE(v);
        ASSERT_EQ(cli("eval --variant " + v + " --data " + dataset() + " --size 64x32", log), 0) << read_file(log);
        const std::string out = read_file(log);
        const ModelInfo m = architecture_info("offnet-" + v);
        ASSERT_TRUE(m.paper_row.has_value());
        char row[128];
        std::snprintf(row, sizeof row, "%8.2f %9.2f %7.2f %8.2f %7.2f", m.paper_row->accuracy, m.paper_row->precision,
                      m.paper_row->recall, m.paper_row->f_score, m.paper_row->iou);
        const size_t at = out.find("paper " + m.paper_name);
        ASSERT_NE(at, std::string::npos) << out;
        EXPECT_NE(out.find(row, at), std::string::npos) << row << "\n" << out;
        EXPECT_NE(out.find(m.name), std::string::npos) << out;
    }
    // RGB + depth on dense depth: the paper's dense-depth row, not the sparse one.
    ASSERT_EQ(cli("eval --variant b2-depth --depth-input dense --data " + dataset() + " --size 64x32", log), 0)
        << read_file(log);
    const std::string out = read_file(log);
    const ModelInfo m = architecture_info("offnet-b2-depth");
    ASSERT_TRUE(m.dense_depth_paper_row.has_value());
    char row[128];
    std::snprintf(row, sizeof row, "%8.2f %9.2f %7.2f %8.2f %7.2f", m.dense_depth_paper_row->accuracy,
                  m.dense_depth_paper_row->precision, m.dense_depth_paper_row->recall, m.dense_depth_paper_row->f_score,
                  m.dense_depth_paper_row->iou);
    const size_t at = out.find("paper OFF-Net RGB + dense depth");
    ASSERT_NE(at, std::string::npos) << out;
    EXPECT_NE(out.find(row, at), std::string::npos) << row << "\n" << out;
    EXPECT_EQ(out.find("paper OFF-Net RGB + sparse depth"), std::string::npos) << out;
}
