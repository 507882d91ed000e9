// The portability report (issue 18): `offnet validate` as a matrix of ops by device configuration.
// - The report holds a cell for every layer of every network: the expected names come from each
//   model's checkpoint entries (which layers have weights), not from validate's own op list.
// - --all-devices runs lavapipe at each --lavapipe-widths width in a child process of its own: the
//   child's device reports the subgroup size that width gives (4 at 128 bits; the test runs one
//   child, at 128, beside the parent at the environment's width).
// - The HTML page, rendered by a real browser (Debian's chromium, headless), shows the matrix with
//   a row per op, failing rows first, and its sorting script ran.
// - A network that throws on a device loses only its own rows (OFFNET_PERTURB=unpool-error).
// - A perturbed shader (OFFNET_PERTURB=linear) makes --compare exit 1 naming the op; a time change
//   is listed without failing; an error grown past the factor fails; reports that cannot be
//   compared exit 2.
#include <gtest/gtest.h>

#include "support/golden_skip.hpp"

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <regex>
#include <set>

#include <nlohmann/json.hpp>

#include "offnet/model.hpp"
#include "support/cli_run.hpp"
#include "support/golden.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using offnet::test::cli;
using offnet::test::on_lavapipe;
using offnet::test::read_file;
using offnet::test::run_command;

namespace {

std::string dir() {
    const std::string d = std::string(OFFNET_BINARY_DIR) + "/portability";
    fs::create_directories(d);
    return d;
}

json read_json(const std::string& path) { return json::parse(read_file(path)); }

bool starts_with(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }
bool ends_with(const std::string& s, const std::string& t) {
    return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
}

const json& configuration(const json& report, const std::string& key) {
    for (const json& c : report["configurations"])
        if (c["key"] == key) return c;
    ADD_FAILURE() << "no configuration '" << key << "' in the report";
    static const json none = {{"key", key},
                              {"status", "missing"},
                              {"lavapipe_width", nullptr},
                              {"device", json::object({{"subgroup_size", 0}})},
                              {"cells", json::array()}};
    return none;
}

std::set<std::string> cell_names(const json& config, const std::string& model) {
    std::set<std::string> out;
    for (const json& c : config["cells"])
        if (c["model"] == model) out.insert(c["op"].get<std::string>());
    return out;
}

// The layers with weights in a checkpoint, as the op names validate must hold for them. OFF-Net:
// the prefix of every .weight entry, with the device's fusions named (the decoder's fuse and
// prediction convs are one head op; linear_cI.proj is head.linear_cI; the dwconv's inner name);
// the CNNs: every conv weight, a row named "<conv> (..." (its BatchNorm folded in).
std::vector<std::string> expected_layers(const std::string& arch) {
    const offnet::StateDict st = offnet::random_model_state(arch, 0);
    std::vector<std::string> out;
    for (const auto& [name, t] : st.tensors) {
        if (!ends_with(name, ".weight")) continue;
        std::string p = name.substr(0, name.size() - 7);
        if (starts_with(arch, "offnet-")) {
            if (starts_with(p, "pam_") || p == "head.conv_seg") continue;  // entries the model does not use
            if (p == "patch_embed1.proj")
                continue;  // 3-channel input conv: only in network.logits (the op has no GEMM form)
            if (starts_with(p, "head.linear_fuse") || p == "head.linear_pred")
                p = "head (upsampling sum, ReLU, prediction)";
            else if (starts_with(p, "head.linear_c") && ends_with(p, ".proj"))
                p = p.substr(0, p.size() - 5);
            else if (ends_with(p, ".mlp.dwconv.dwconv"))
                p = p.substr(0, p.size() - 7);
            out.push_back(p);
        } else if (t.shape.size() == 4) {
            out.push_back(p + " (");  // a prefix: "<conv> (+<bn>)", "(upsample, ...", "(unpool, ...", "(no BN)"
        }
    }
    return out;
}

// `fp16_only_kernels`: the fp16 configuration, where the decoder head (fp32-only kernel) has no cell.
void expect_every_layer(const json& config, const std::string& arch, bool fp16_only_kernels = false) {
    const std::set<std::string> cells = cell_names(config, arch);
    const std::vector<std::string> want = expected_layers(arch);
    ASSERT_GT(want.size(), 20u) << arch;
    for (const std::string& w : want) {
        if (fp16_only_kernels && w == "head (upsampling sum, ReLU, prediction)") continue;
        const bool prefix = ends_with(w, " (");
        bool found = false;
        for (const std::string& c : cells) found = found || (prefix ? starts_with(c, w) : c == w);
        EXPECT_TRUE(found) << arch << ": no cell for layer '" << w << "' in " << config["key"];
    }
    EXPECT_TRUE(cells.count("network.logits")) << arch << " in " << config["key"];
}

bool chromium_available() { return run_command("command -v chromium > /dev/null 2>&1") == 0; }

// The page after the browser ran its script (--dump-dom serialises the live DOM).
std::string rendered_dom(const std::string& html, const std::string& out) {
    const std::string profile = out + ".profile";  // one per page: two browsers never share one
    fs::remove_all(profile);
    const int rc = run_command(
        "chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
        "--disable-component-update --disable-sync --user-data-dir=" +
        profile + " --dump-dom 'file://" + html + "' > " + out + " 2> " + out + ".log");
    EXPECT_EQ(rc, 0) << read_file(out + ".log");
    return read_file(out);
}

size_t count(const std::string& text, const std::string& needle) {
    size_t n = 0;
    for (size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + 1)) ++n;
    return n;
}

// The report of b1 at 64x64 (fp32) named `name`.json, made with `env` before the command.
std::string b1_report(const std::string& name, const std::string& env) {
    const std::string p = dir() + "/" + name + ".json", log = dir() + "/" + name + ".log";
    EXPECT_EQ(cli("validate --variant b1 --size 64x64 --json " + p, log, env), 0) << read_file(log);
    return p;
}

// That report on the test device, made once.
const std::string& baseline_report() {
    static const std::string path = b1_report("b1", "");
    return path;
}

// The same report on lavapipe: the baseline where the suite runs there, else made once with it.
const std::string& lavapipe_report() {
    if (on_lavapipe().empty()) return baseline_report();
    static const std::string path = b1_report("b1_lavapipe", on_lavapipe());
    return path;
}

}  // namespace

TEST(Portability, EveryLayerOfEveryNetworkIsACell) {
    const std::string report = dir() + "/networks.json", log = dir() + "/networks.log";
    ASSERT_EQ(cli("validate --models b2,sne-roadseg,fusenet --size 64x64 --json " + report, log), 0) << read_file(log);
    const json r = read_json(report);
    EXPECT_EQ(r["schema"], "offnet-portability/1");
    ASSERT_EQ(r["configurations"].size(), 1u);
    const json& c = r["configurations"][0];
    EXPECT_EQ(c["status"], "ok");
    for (const char* arch : {"offnet-b2", "sne-roadseg", "fusenet"}) expect_every_layer(c, arch);
    EXPECT_EQ(cell_names(c, "sensor"), (std::set<std::string>{"frame.normals", "frame.rgb", "frame.sn"}));
    for (const json& cell : c["cells"]) {
        if (cell["op"] == "frame.normals") {
            EXPECT_NE(cell["variant"].get<std::string>().find("sne_normals"), std::string::npos) << cell["variant"];
        }
    }
    // The limits and features the kernels depend on, the tool, the CPU.
    for (const char* f : {"name", "driver", "driver_version", "api_version", "subgroup_size", "max_shared_memory_bytes",
                          "max_storage_buffer_range", "max_texel_buffer_elements", "fp16_storage", "int64",
                          "max_push_constants_bytes", "max_per_stage_storage_buffers"})
        EXPECT_TRUE(c["device"].contains(f)) << f;
    EXPECT_EQ(c["device"]["limits"], "device");  // the limits the engine used (OFFNET_DEVICE_LIMITS unset)
    EXPECT_TRUE(r["tool"]["version"].is_string());
    EXPECT_TRUE(r.contains("cpu"));
    // Every cell: within its named tolerance, its margin the share of it used, a device time (lavapipe
    // has timestamps), and the shader variants it dispatched.
    for (const json& cell : c["cells"]) {
        const std::string id = cell["model"].get<std::string>() + "/" + cell["op"].get<std::string>();
        EXPECT_TRUE(cell["passed"].get<bool>()) << id;
        ASSERT_TRUE(cell["margin"].is_number()) << id;
        EXPECT_LE(cell["margin"].get<double>(), 1.0) << id;
        EXPECT_GE(cell["margin"].get<double>(), 0.0) << id;
        EXPECT_TRUE(cell["tolerance"].is_string()) << id;
        EXPECT_TRUE(cell["device_ms"].is_number()) << id;
        EXPECT_TRUE(cell["variant"].is_string()) << id;
    }
}

TEST(Portability, AllDevicesRunsEachLavapipeWidthInItsOwnProcessAndThePageShowsTheMatrix) {
    const std::string report = dir() + "/all.json", html = dir() + "/all.html", log = dir() + "/all.log";
    // One child width: the 512 child cost ~355 s on a 2-core Zen 3 (AVX2 runs 16-lane code as two
    // halves), half of CI's 256 stage's tail; every test of the fast suite runs at 512 anyway.
    ASSERT_EQ(cli("validate --all-devices --lavapipe-widths 128 --variant b1 --size 64x64 --json " + report +
                      " --html " + html,
                  log, on_lavapipe()),
              0)
        << read_file(log);
    const json r = read_json(report);
    // lavapipe's subgroup is its vector width in floats: 4 at 128 bits (the parent runs at the
    // environment's width, so these come from the child).
    for (const std::string key : {"llvmpipe w128 fp32", "llvmpipe w128 fp16"}) {
        const json& c = configuration(r, key);
        EXPECT_EQ(c["device"]["subgroup_size"], 4) << key;
        EXPECT_EQ(c["status"], "ok") << key;
        EXPECT_EQ(c["lavapipe_width"], 128) << key;
        expect_every_layer(c, "offnet-b1", key.find("fp16") != std::string::npos);
    }
    // fp16 storage: the same layers in binary16, held to the fp16 bar; no sensor rows (no fp16 form).
    const json& f16 = configuration(r, "llvmpipe w128 fp16");
    EXPECT_TRUE(cell_names(f16, "sensor").empty());
    for (const json& cell : f16["cells"])
        if (cell["op"] != "network.logits") {
            EXPECT_EQ(cell["tolerance"], "fp16_op") << cell["op"];
        }
    EXPECT_TRUE(r["passed"].get<bool>());
    // The console shows one child's seconds once: on its fp32 row, not again on its fp16 row.
    const std::string console = read_file(log);
    const auto row = [&](const std::string& key) {
        const size_t at = console.find("  " + key + " ");
        return at == std::string::npos ? std::string() : console.substr(at, console.find('\n', at) - at);
    };
    EXPECT_TRUE(std::regex_search(row("llvmpipe w128 fp32"), std::regex(" [0-9]+\\.[0-9]  "))) << console;
    EXPECT_FALSE(std::regex_search(row("llvmpipe w128 fp16"), std::regex(" [0-9]+\\.[0-9]  "))) << console;

    if (!chromium_available()) OFFNET_GOLDEN_SKIP() << "chromium missing (apt-get install chromium)";
    const std::string dom = rendered_dom(html, dir() + "/all.dom.html");
    std::set<std::string> ops;
    for (const json& c : r["configurations"])
        for (const json& cell : c["cells"])
            ops.insert(cell["model"].get<std::string>() + "/" + cell["op"].get<std::string>());
    EXPECT_EQ(count(dom, "<tr data-op="), ops.size()) << "one matrix row per op";
    EXPECT_NE(dom.find("data-sortable=\"ready\""), std::string::npos) << "the sorting script did not run";
    for (const json& c : r["configurations"])
        EXPECT_NE(dom.find(">" + c["key"].get<std::string>() + "</th>"), std::string::npos) << c["key"];
    EXPECT_NE(dom.find("data-op=\"offnet-b1/block1.0.attn.q\""), std::string::npos);
    EXPECT_NE(dom.find("None: every cell is within its tolerance."), std::string::npos);
}

// A network that throws on a device (here FuseNet, whose max-unpool conv is made to throw with
// OFFNET_PERTURB=unpool-error) costs only its own rows: the child of --all-devices still writes a
// report, with the error in its configuration and one failing "(did not run)" cell for FuseNet,
// and the sensor pipeline's and OFF-Net's rows are all there. (Before, the child's exception
// lost the whole device's rows.)
TEST(Portability, ANetworkThatFailsToRunCostsOnlyItsOwnRows) {
    const std::string report = dir() + "/unpool_error.json", html = dir() + "/unpool_error.html",
                      log = dir() + "/unpool_error.log";
    EXPECT_EQ(cli("validate --all-devices --models fusenet,b1 --size 64x64 --storages fp32 --json " + report +
                      " --html " + html,
                  log, on_lavapipe() + " OFFNET_PERTURB=unpool-error"),
              1)
        << read_file(log);
    const std::string text = read_file(log);
    // Either unpooling conv's form throws: conv2d_unpool2 or conv2d_winograd_unpool2.
    EXPECT_NE(text.find("fusenet: conv2d_"), std::string::npos) << text;
    EXPECT_NE(text.find("unpool2: failed on purpose"), std::string::npos) << text;
    const json r = read_json(report);
    EXPECT_FALSE(r["passed"].get<bool>());
    bool lavapipe_seen = false;
    for (const json& c : r["configurations"]) {
        if (c["device"]["driver"].get<std::string>().find("llvmpipe") == std::string::npos) continue;
        lavapipe_seen = true;
        EXPECT_EQ(c["status"], "failed") << c["key"];
        ASSERT_TRUE(c["error"].is_string()) << c.dump();
        EXPECT_NE(c["error"].get<std::string>().find("unpool2: failed on purpose"), std::string::npos) << c["error"];
        EXPECT_EQ(cell_names(c, "fusenet"), std::set<std::string>{"(did not run)"}) << c["key"];
        for (const json& cell : c["cells"])
            if (cell["model"] == "fusenet") {
                EXPECT_FALSE(cell["passed"].get<bool>());
                EXPECT_TRUE(cell["margin"].is_null()) << "a part that did not run has no figures";
            } else {
                EXPECT_TRUE(cell["passed"].get<bool>()) << cell["model"] << "/" << cell["op"];
            }
        EXPECT_FALSE(cell_names(c, "sensor").empty()) << c["key"];
        expect_every_layer(c, "offnet-b1");
    }
    EXPECT_TRUE(lavapipe_seen) << "no lavapipe configuration in " << report;
    // The page shows the stand-in as "did not run" (grey), not as a numeric failure.
    const std::string page = read_file(html);
    EXPECT_NE(page.find(">did not run</td>"), std::string::npos) << html;
    EXPECT_EQ(page.find("FAIL (non-finite)"), std::string::npos) << html;

    // --compare: a copy of the report in which FuseNet ran (its stand-in replaced by one passing
    // cell) as OLD: FuseNet not running is one regression with NEW's error, and none of its ops
    // is listed on its own; the other way round it "runs again", not a regression.
    json ran = r;
    for (json& c : ran["configurations"])
        for (json& cell : c["cells"])
            if (cell["model"] == "fusenet") {
                cell["op"] = "conv1 (+bn1)";
                cell["passed"] = true;
                cell["margin"] = cell["max_abs"] = cell["max_rel"] = cell["nmse"] = 0.0;
            }
    const std::string ran_path = dir() + "/fusenet_ran.json", cmp = dir() + "/unpool_compare.json";
    std::ofstream(ran_path) << ran.dump();
    EXPECT_EQ(cli("validate --compare " + ran_path + " " + report + " --json " + cmp, log), 1) << read_file(log);
    json out = read_json(cmp);
    int did_not_run = 0;
    for (const json& change : out["changes"]) {
        EXPECT_EQ(change["cell"].get<std::string>().rfind("fusenet/", 0) == 0, change["kind"] == "network did not run")
            << change.dump();
        if (change["kind"] == "network did not run") {
            ++did_not_run;
            EXPECT_TRUE(change["regression"].get<bool>());
            EXPECT_NE(change["detail"].get<std::string>().find("unpool2: failed on purpose"), std::string::npos)
                << change.dump();
        }
    }
    EXPECT_EQ(did_not_run, int(r["configurations"].size())) << "one per configuration: " << out.dump();
    EXPECT_EQ(out["regressions"].get<int>(), did_not_run) << out.dump();
    EXPECT_EQ(cli("validate --compare " + report + " " + ran_path + " --json " + cmp, log), 0) << read_file(log);
    out = read_json(cmp);
    ASSERT_EQ(out["changes"].size(), r["configurations"].size()) << out.dump();
    for (const json& change : out["changes"]) EXPECT_EQ(change["kind"], "network runs again") << change.dump();
}

TEST(Portability, ComparePerturbedShaderExitsOneNamingTheOp) {
    const std::string old_report = baseline_report();
    const std::string bad = dir() + "/b1_perturbed.json", bad_html = dir() + "/b1_perturbed.html",
                      log = dir() + "/compare.log";
    EXPECT_EQ(cli("validate --variant b1 --size 64x64 --json " + bad + " --html " + bad_html, log,
                  "OFFNET_PERTURB=linear"),
              1)
        << read_file(log);
    // The perturbed linear (every output + 1e-2) fails the GEMM cells: a regression, named.
    EXPECT_EQ(cli("validate --compare " + old_report + " " + bad + " --json " + dir() + "/compare.json", log), 1)
        << read_file(log);
    const std::string text = read_file(log);
    EXPECT_NE(text.find("REGRESSION"), std::string::npos) << text;
    EXPECT_NE(text.find("offnet-b1/block1.0.attn.q"), std::string::npos) << text;
    EXPECT_NE(text.find("verdict pass -> FAIL"), std::string::npos) << text;
    const json cmp = read_json(dir() + "/compare.json");
    EXPECT_GT(cmp["regressions"].get<int>(), 0);
    // A report compared with itself: nothing changed.
    EXPECT_EQ(cli("validate --compare " + old_report + " " + old_report, log), 0) << read_file(log);
    EXPECT_NE(read_file(log).find("no accuracy regression (0 other changes)"), std::string::npos) << read_file(log);

    // Edited copies: one op 5x slower (listed, not a regression); one op's NMSE 1000x larger at
    // half its tolerance (a regression); an op gone (a regression).
    json base = read_json(old_report);
    json& cells = base["configurations"][0]["cells"];
    size_t q = 0;
    while (q < cells.size() && cells[q]["op"] != "block1.0.attn.q") ++q;
    ASSERT_LT(q, cells.size());
    // A copy of `base` edited (the whole report, or only cell q), written as dir()/NAME.json.
    const auto write_edited = [&](const std::string& name, const std::function<void(json&)>& edit) {
        json copy = base;
        edit(copy);
        const std::string p = dir() + "/" + name + ".json";
        std::ofstream(p) << copy.dump();
        return p;
    };
    const auto write_variant = [&](const std::string& name, const std::function<void(json&)>& edit) {
        return write_edited(name, [&](json& report) { edit(report["configurations"][0]["cells"][q]); });
    };
    const std::string slower =
        write_variant("slower", [](json& c) { c["device_ms"] = std::max(1.0, c["device_ms"].get<double>()) * 5; });
    json& base_q = cells[q];
    base_q["device_ms"] = std::max(1.0, base_q["device_ms"].get<double>());
    const std::string base_path = dir() + "/base_edited.json";
    std::ofstream(base_path) << base.dump();
    EXPECT_EQ(cli("validate --compare " + base_path + " " + slower, log), 0) << read_file(log);
    EXPECT_NE(read_file(log).find(" slower "), std::string::npos) << read_file(log);  // the kind column
    const std::string grown = write_variant("grown", [](json& c) {
        c["nmse"] = std::max(1e-14, c["nmse"].get<double>()) * 1000;
        c["margin"] = 0.5;
    });
    base_q["nmse"] = std::max(1e-14, base_q["nmse"].get<double>());
    std::ofstream(base_path) << base.dump();
    EXPECT_EQ(cli("validate --compare " + base_path + " " + grown, log), 1) << read_file(log);
    EXPECT_NE(read_file(log).find("nmse grew"), std::string::npos) << read_file(log);
    const std::string gone_path =
        write_edited("gone", [&](json& report) { report["configurations"][0]["cells"].erase(q); });
    EXPECT_EQ(cli("validate --compare " + base_path + " " + gone_path, log), 1) << read_file(log);
    EXPECT_NE(read_file(log).find("cell missing"), std::string::npos) << read_file(log);

    // A cell or a configuration twice: which copy counts cannot be known (exit 2), so a failing
    // copy cannot hide behind a passing one.
    const std::string twice_path = write_edited("cell_twice", [&](json& report) {
        json failing_copy = report["configurations"][0]["cells"][q];
        failing_copy["passed"] = false;
        report["configurations"][0]["cells"].push_back(failing_copy);
    });
    EXPECT_EQ(cli("validate --compare " + base_path + " " + twice_path, log), 2) << read_file(log);
    EXPECT_NE(read_file(log).find("holds cell 'offnet-b1/block1.0.attn.q"), std::string::npos) << read_file(log);
    const std::string config_twice = write_edited("config_twice", [](json& report) {
        report["configurations"].push_back(report["configurations"][0]);
    });
    EXPECT_EQ(cli("validate --compare " + config_twice + " " + base_path, log), 2) << read_file(log);
    EXPECT_NE(read_file(log).find("OLD report holds configuration"), std::string::npos) << read_file(log);
    // Control characters in a report's text reach the terminal escaped: an ESC sequence or a CR
    // cannot clear the screen or forge a line.
    const std::string hostile_path =
        write_variant("hostile_names", [](json& c) { c["op"] = "evil\x1b[2J\rREGRESSION forged"; });
    cli("validate --compare " + base_path + " " + hostile_path, log);
    EXPECT_EQ(read_file(log).find('\x1b'), std::string::npos) << read_file(log);
    EXPECT_EQ(read_file(log).find('\r'), std::string::npos) << read_file(log);
    EXPECT_NE(read_file(log).find("evil\\x1b[2J\\x0dREGRESSION forged"), std::string::npos) << read_file(log);

    // Not comparable: other sizes, another kind of JSON, a missing file (exit 2, naming why).
    const std::string other = write_edited("other_size", [](json& report) {
        report["network_size"] = json::array({128, 64});
    });
    EXPECT_EQ(cli("validate --compare " + base_path + " " + other, log), 2);
    EXPECT_NE(read_file(log).find("different sizes"), std::string::npos) << read_file(log);
    std::ofstream(dir() + "/not_a_report.json") << R"({"schema": "offnet-eval/2"})";
    EXPECT_EQ(cli("validate --compare " + base_path + " " + dir() + "/not_a_report.json", log), 2);
    EXPECT_NE(read_file(log).find("offnet-portability/1"), std::string::npos) << read_file(log);
    EXPECT_EQ(cli("validate --compare " + base_path, log), 2) << "one report";

    // The perturbed report's page lists its failing cells first.
    if (!chromium_available()) OFFNET_GOLDEN_SKIP() << "chromium missing (apt-get install chromium)";
    const std::string dom = rendered_dom(bad_html, dir() + "/perturbed.dom.html");
    const size_t first_row = dom.find("<tr data-op=");
    ASSERT_NE(first_row, std::string::npos);
    EXPECT_NE(dom.substr(first_row, dom.find('>', first_row) - first_row).find("data-failing=\"1\""), std::string::npos)
        << "the first matrix row is not a failing one";
    EXPECT_NE(dom.find("<table id=\"failing\">"), std::string::npos);
}

// Two drivers: SwiftShader (Chromium's software Vulkan, independent of Mesa) against this run's
// lavapipe. Their configurations have other keys, so --compare by key finds nothing in common
// (every configuration missing: exit 1); --across-drivers pairs them by storage and compares every
// cell. An error that grew within its tolerance is listed, a cell that fails on one driver only
// is a regression.
TEST(Portability, CompareAcrossDriversPairsLavapipeWithSwiftShader) {
    const std::string icd = "/usr/lib/chromium/vk_swiftshader_icd.json";
    if (!fs::exists(icd)) OFFNET_GOLDEN_SKIP() << icd << " missing (apt-get install chromium)";
    const std::string lavapipe = lavapipe_report(), swiftshader = dir() + "/b1_swiftshader.json",
                      log = dir() + "/across.log", cmp = dir() + "/across.json";
    ASSERT_EQ(cli("validate --variant b1 --size 64x64 --json " + swiftshader, log, "VK_ICD_FILENAMES=" + icd), 0)
        << read_file(log);
    const json ss = read_json(swiftshader);
    ASSERT_EQ(ss["configurations"].size(), 1u);
    EXPECT_EQ(ss["configurations"][0]["key"], "SwiftShader Device fp32");

    EXPECT_EQ(cli("validate --compare " + lavapipe + " " + swiftshader, log), 1) << read_file(log);
    EXPECT_NE(read_file(log).find("configuration missing"), std::string::npos) << read_file(log);

    EXPECT_EQ(cli("validate --compare " + lavapipe + " " + swiftshader + " --across-drivers --json " + cmp, log), 0)
        << read_file(log);
    const json c = read_json(cmp);
    EXPECT_EQ(c["pairing"], "storage");
    const json lp = read_json(lavapipe);
    const std::string pair = lp["configurations"][0]["key"].get<std::string>() + " -> SwiftShader Device fp32";
    EXPECT_EQ(c["compared_cells"].get<size_t>(), lp["configurations"][0]["cells"].size());
    for (const json& change : c["changes"]) {
        EXPECT_EQ(change["configuration"], pair) << change.dump();
        EXPECT_FALSE(change["regression"].get<bool>()) << change.dump();
    }

    // A cell that fails on SwiftShader only: a regression, named.
    json edited = ss;
    json& cell = edited["configurations"][0]["cells"][0];
    cell["passed"] = false;
    cell["margin"] = 3.0;
    const std::string failing = dir() + "/b1_swiftshader_failing.json";
    std::ofstream(failing) << edited.dump();
    EXPECT_EQ(cli("validate --compare " + lavapipe + " " + failing + " --across-drivers", log), 1) << read_file(log);
    EXPECT_NE(read_file(log).find("verdict pass -> FAIL"), std::string::npos) << read_file(log);
    EXPECT_NE(read_file(log).find(cell["model"].get<std::string>() + "/" + cell["op"].get<std::string>()),
              std::string::npos)
        << read_file(log);
    // --across-drivers belongs to --compare.
    EXPECT_EQ(cli("validate --variant b1 --size 64x64 --across-drivers", log), 2) << read_file(log);
}
