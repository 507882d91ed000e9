// offnet validate: device vs CPU reference, stage by stage and op by op, as a portability report.
//   validate                 one device (--device), one or more models, fp32 and/or fp16 storage
//   validate --all-devices   every Vulkan device (and lavapipe at each --lavapipe-widths), each
//                            configuration in a child process, merged into one report
//   validate --compare A B   what changed between two reports; exit 1 on an accuracy regression
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <new>
#include <sstream>

#include "app_common.hpp"
#include "child_process.hpp"
#include "frames.hpp"
#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/orfd_dataset.hpp"
#include "offnet/validation.hpp"
#include "portability_report.hpp"
#include "report_json.hpp"

namespace offnet::cli {
namespace {

std::vector<std::string> split_list(const std::string& s) {
    std::vector<std::string> out;
    std::stringstream in(s);
    for (std::string item; std::getline(in, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}

// The models to check: --weights (one checkpoint), or seeded random checkpoints of each --models
// entry (or of --variant, default b2). Loaded one at a time by the caller (SNE-RoadSeg's is 805 MB).
struct ModelChoice {
    std::string architecture;  // "" for --weights: known once loaded
    std::string weights;       // path, "" for seeded random weights
};

std::vector<ModelChoice> model_choices(const Args& args) {
    if (args.has("models") && (args.has("weights") || args.has("variant")))
        throw UsageError("--models gives seeded random checkpoints of several models: not with --weights or --variant");
    if (args.has("weights")) return {{"", args.get("weights")}};
    std::vector<ModelChoice> out;
    for (const std::string& m : split_list(args.get("models", args.get("variant", "b2"))))
        out.push_back({architecture_name(m, args.has("models") ? "--models" : "--variant"), ""});
    if (out.empty())
        throw UsageError(args.has("models")
                             ? "--models: expected a comma-separated list, e.g. b2,sne-roadseg,fusenet"
                             : "--variant '" + args.get("variant") + "': expected b1..b5 or a model name");
    return out;
}

// A checkpoint's size rule on its entries, before its data is read.
StateDict load_choice(const ModelChoice& m, uint32_t seed, int w, int h) {
    if (!m.weights.empty())
        return load_checked_checkpoint(m.weights, [&](const ModelInfo& info) { check_size_flag(info, w, h); });
    return random_model_state(m.architecture, seed);
}

// The size rule of each seeded random model (--variant, --models) from its registry row, before
// any device, frame or model work; a checkpoint's is load_choice's.
void check_random_choices_take(const std::vector<ModelChoice>& models, int w, int h) {
    for (const ModelChoice& m : models)
        if (m.weights.empty()) check_size_flag(architecture_info(m.architecture), w, h);
}

// --storages fp32 | fp16 | fp32,fp16 | auto (fp32, and fp16 where the device has fp16 storage);
// `fallback` where the flag is not given.
std::vector<std::string> storages(const Args& args, const DeviceInfo& device, const std::string& fallback) {
    const std::string s = args.get("storages", fallback);
    if (s == "auto")
        return device.fp16_storage ? std::vector<std::string>{"fp32", "fp16"} : std::vector<std::string>{"fp32"};
    std::vector<std::string> out = split_list(s);
    for (const std::string& x : out) {
        if (x != "fp32" && x != "fp16")
            throw UsageError("--storages " + s + ": expected fp32, fp16, fp32,fp16 or auto");
        if (x == "fp16" && !device.fp16_storage)
            throw Error("--storages fp16: device '" + device.name +
                        "' has no 16-bit storage (storageBuffer16BitAccess)");
    }
    if (out.empty()) throw UsageError("--storages: expected fp32, fp16, fp32,fp16 or auto");
    // fp32 first, each once (the sensor rows go with fp32).
    std::vector<std::string> ordered;
    for (const char* k : {"fp32", "fp16"})
        if (std::find(out.begin(), out.end(), k) != out.end()) ordered.emplace_back(k);
    return ordered;
}

void print_rows(const std::string& title, const std::vector<ValidationRow>& rows) {
    std::printf("%s\n", title.c_str());
    std::printf("  %-40s %10s %10s %10s %6s %9s  %s\n", "stage / layer", "max abs", "max rel", "NMSE", "margin",
                "device ms", "verdict (tolerance)");
    for (const auto& r : rows) {
        char ms[32] = "-";
        if (r.device_ms >= 0) std::snprintf(ms, sizeof ms, "%.3f", r.device_ms);
        std::printf("  %-40s %10.3e %10.3e %10.3e %5.0f%% %9s  %s (abs %.0e + rel %.0e, nmse %.0e)\n", r.name.c_str(),
                    r.max_abs, r.max_rel, r.nmse, std::min(r.margin * 100, 999.0), ms, r.passed ? "ok  " : "FAIL",
                    r.tol_abs, r.tol_rel, r.tol_nmse);
    }
}

void write_outputs(const Args& args, const Json& report) {
    if (args.has("json")) write_json_report(args.get("json"), report);
    if (args.has("html")) write_file_atomic(args.get("html"), portability_html(report), "HTML report");
}

// One device's report while validate fills it: a configuration per storage, the failing rows and
// the parts that did not run.
class DeviceReport {
public:
    DeviceReport(const DeviceInfo& device, std::vector<std::string> kinds, int w, int h, const std::string& frame)
        : kinds_(std::move(kinds)) {
        report_ = report_base(kPortabilitySchema);
        report_["network_size"] = Json::array({w, h});
        report_["frame"] = frame;
        report_["models"] = Json::array();
        report_["lavapipe_widths"] = nullptr;
        report_["configurations"] = Json::array();
        for (const std::string& k : kinds_) report_["configurations"].push_back(configuration_json(device, k));
    }

    void add_model(Json model) { report_["models"].push_back(std::move(model)); }

    // A part (the sensor pipeline, or one network in one storage) that fails to run on this device
    // costs only its own rows: its error goes into the configuration's "error", one failing
    // kDidNotRunOp cell stands in for its rows, and the other parts still run. A device limit the
    // network exceeds (InvalidArgument from the model's upload) is such a failure; a --size the
    // network cannot take is checked before (a usage error), and an interrupt ends the command.
    // After a lost device the engine refuses all work, so each later part fails the same way.
    void run_part(size_t config, const std::string& model, const std::string& title,
                  const std::function<std::vector<ValidationRow>()>& validate) {
        std::string error;
        try {
            Phase phase("validate: " + title);
            const std::vector<ValidationRow> rows = validate();
            phase.done(std::to_string(rows.size()) + " rows");
            print_rows(title, rows);
            add_rows(config, model, rows);
            return;
        } catch (const Interrupted&) {
            throw;
        } catch (const Error& e) {
            error = e.what();
        } catch (const std::bad_alloc&) {
            error = "out of host memory";
        }
        add_did_not_run(config, model, title, error);
    }

    // Each configuration's status, the report's verdict; the finished report.
    const Json& finish() {
        for (Json& c : report_["configurations"]) {
            bool ok = true;
            for (const Json& cell : c["cells"]) ok = ok && cell["passed"].get<bool>();
            c["status"] = ok ? "ok" : "failed";
        }
        report_["passed"] = failing_.empty();
        return report_;
    }

    // The verdict line(s); the exit status (1: a row failed or a part did not run).
    int print_verdict() const {
        size_t cells = 0;
        for (const Json& c : report_["configurations"]) cells += c["cells"].size();
        if (failing_.empty()) {
            std::printf("validate: all %zu rows within tolerance\n", cells);
            return 0;
        }
        std::printf("validate: %zu of %zu rows FAILED:", failing_.size(), cells);
        for (const auto& f : failing_) std::printf(" %s;", f.c_str());
        std::printf("\n");
        if (!did_not_run_.empty()) {
            std::printf("validate: %zu part%s did not run:", did_not_run_.size(), did_not_run_.size() == 1 ? "" : "s");
            for (const auto& f : did_not_run_) std::printf(" %s;", f.c_str());
            std::printf(" (errors above and in the report's \"error\")\n");
        }
        return 1;
    }

private:
    void add_rows(size_t config, const std::string& model, const std::vector<ValidationRow>& rows) {
        for (const ValidationRow& r : rows) {
            report_["configurations"][config]["cells"].push_back(cell_json(model, r));
            if (!r.passed) failing_.push_back(kinds_[config] + " " + model + "/" + r.name);
        }
    }

    void add_did_not_run(size_t config, const std::string& model, const std::string& title, const std::string& error) {
        std::printf("%s\n  did not run: %s\n", title.c_str(), error.c_str());
        std::fflush(stdout);
        std::fprintf(stderr, "offnet validate: %s did not run: %s\n", title.c_str(), error.c_str());
        ValidationRow stand_in;
        stand_in.name = kDidNotRunOp;
        stand_in.max_abs = stand_in.max_rel = stand_in.nmse = stand_in.margin = INFINITY;
        add_rows(config, model, {stand_in});
        Json& config_error = report_["configurations"][config]["error"];
        const std::string entry = model + ": " + error;
        config_error = config_error.is_string() ? config_error.get<std::string>() + "; " + entry : entry;
        did_not_run_.push_back(kinds_[config] + " " + model);
    }

    Json report_;
    std::vector<std::string> kinds_, failing_, did_not_run_;
};

// One model's rows in each storage it has, after checking that it takes the size.
void validate_model(Engine& engine, const ModelChoice& m, uint32_t seed, int w, int h,
                    const std::vector<std::string>& kinds, DeviceReport& report) {
    const StateDict state = load_choice(m, seed, w, h);
    const ModelInfo info = identify_model(state);
    report.add_model({{"architecture", info.architecture},
                      {"name", info.name},
                      {"weights", m.weights.empty() ? Json(nullptr) : Json(m.weights)},
                      {"weights_sha256", m.weights.empty() ? Json(nullptr) : Json(sha256_file(m.weights))},
                      {"seed", m.weights.empty() ? Json(seed) : Json(nullptr)}});
    for (size_t k = 0; k < kinds.size(); ++k) {
        ValidationOptions opt;
        opt.fp16_storage = kinds[k] == "fp16";
        if (opt.fp16_storage && !info.fp16_storage) {
            note("validate: %s has no fp16 storage form: no fp16 rows for it\n", info.architecture.c_str());
            continue;
        }
        report.run_part(k, info.architecture,
                        info.architecture + " (" + (m.weights.empty() ? "seeded random" : "checkpoint") + " weights, " +
                            kinds[k] + " storage)",
                        [&] { return validate_network(engine, state, w, h, opt); });
    }
}

int run_one_device(const Args& args) {
    if (!args.positional().empty())
        throw UsageError("unexpected argument '" + args.positional()[0] + "' (only --compare takes two reports)");
    if (args.has("lavapipe-widths")) throw UsageError("--lavapipe-widths goes with --all-devices");
    int w = 320, h = 192;
    args.get_size("size", w, h);
    const std::vector<ModelChoice> models = model_choices(args);
    check_random_choices_take(models, w, h);
    const uint32_t seed = static_cast<uint32_t>(args.get_int("seed", 0, 0, 2147483647));
    Engine engine(device_options(args));
    describe_device(engine.device());
    const std::vector<std::string> kinds = storages(args, engine.device(), "fp32");
    const std::string data = args.get("data", repo_dir() + "/data/orfd-examples/y0613_1242");
    auto frames = list_orfd_frames(data, args.get("split", "testing"), kOrfdInferParts);
    require_complete(frames);

    DeviceReport report(engine.device(), kinds, w, h, frames[0].image);
    std::printf("offnet validate on %s (%s; network rows at %dx%d, frame %s)\n", engine.device().name.c_str(),
                engine.device().driver.c_str(), w, h, frames[0].timestamp.c_str());
    // The sensor pipeline has no fp16 form: its rows go with the fp32 configuration, if any.
    if (kinds[0] == "fp32")
        report.run_part(0, "sensor", "sensor pipeline", [&] {
            return validate_frame(engine, frames[0].image, frames[0].dense_depth, frames[0].calib, 1280, 704);
        });
    for (const ModelChoice& m : models) validate_model(engine, m, seed, w, h, kinds, report);
    write_outputs(args, report.finish());
    return report.print_verdict();
}

// The last `lines` lines of a child's log, joined with " | ": read from its last 64 KiB only (a
// child that looped on a message can leave a log of any size), each line cut to 300 characters.
std::string tail_of(const std::string& path, size_t lines) {
    constexpr std::streamoff kTailBytes = 64 * 1024;
    constexpr size_t kLineChars = 300;
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    if (!in) return "";
    const std::streamoff size = in.tellg();
    const bool cut = size > kTailBytes;
    // Past a cut, the first line read is partial unless the byte before it ends a line; a
    // partial line is kept only when it is the only one (a log of one endless line).
    bool partial = false;
    if (cut) {
        in.seekg(size - kTailBytes - 1);
        partial = in.get() != '\n';
    } else {
        in.seekg(0);
    }
    std::vector<std::string> kept;
    bool first = true;
    for (std::string l; std::getline(in, l); first = false) {
        if (first && partial && in.peek() != std::char_traits<char>::eof()) continue;
        if (l.size() > kLineChars) l = l.substr(0, kLineChars) + "...";
        kept.push_back(std::move(l));
        if (kept.size() > lines) kept.erase(kept.begin());
    }
    std::string out;
    for (const std::string& l : kept) out += (out.empty() ? "" : " | ") + l;
    return out;
}

// A lavapipe device (only those are run at other widths) as a child at another vector width sees
// it: "N bits" in its name is that width, and its subgroup is that many bits of 32-bit lanes (what
// a failed child's stand-in rows report; the other limits do not depend on the width).
DeviceInfo at_width(DeviceInfo d, int width) {
    const size_t bits = d.name.find(" bits)");
    const size_t start = d.name.rfind(' ', bits == std::string::npos ? 0 : bits - 1);
    if (bits != std::string::npos && start != std::string::npos)
        d.name = d.name.substr(0, start + 1) + std::to_string(width) + d.name.substr(bits);
    d.subgroup_size = static_cast<uint32_t>(width / 32);
    return d;
}

// Every network of the engine (the paper's three), as --all-devices checks them by default.
constexpr const char* kEveryNetwork = "b2,sne-roadseg,fusenet";

// --lavapipe-widths: each of 128, 256, 512 at most once.
std::vector<int> lavapipe_widths_of(const Args& args) {
    std::vector<int> widths;
    for (const std::string& s : split_list(args.get("lavapipe-widths", ""))) {
        if (s != "128" && s != "256" && s != "512")
            throw UsageError("--lavapipe-widths " + args.get("lavapipe-widths") +
                             ": expected a list of 128, 256, 512 (LP_NATIVE_VECTOR_WIDTH)");
        if (std::find(widths.begin(), widths.end(), std::stoi(s)) != widths.end())
            throw UsageError("--lavapipe-widths " + args.get("lavapipe-widths") + ": " + s + " is listed twice");
        widths.push_back(std::stoi(s));
    }
    if (args.has("lavapipe-widths") && widths.empty()) throw UsageError("--lavapipe-widths: expected e.g. 128,256,512");
    return widths;
}

// The children's flags, checked once here rather than failing in every child.
void check_child_flags(const Args& args) {
    int w = 320, h = 192;
    args.get_size("size", w, h);
    check_random_choices_take(model_choices(args), w, h);
    args.get_int("seed", 0, 0, 2147483647);
    if (args.has("storages")) {
        DeviceInfo any;
        any.fp16_storage = true;  // the spelling only: each child checks its own device
        storages(args, any, "auto");
    }
}

// One child run: a device, and for lavapipe the vector width set for it.
struct DeviceJob {
    DeviceInfo device;
    int width = 0;  // lavapipe vector width set for the child, 0 = the environment's
    std::string key_suffix;
};

std::vector<DeviceJob> plan_device_jobs(const std::vector<DeviceInfo>& devices, const std::vector<int>& widths) {
    std::vector<DeviceJob> jobs;
    bool any_lavapipe = false;
    for (const DeviceInfo& d : devices) {
        const bool lavapipe = d.driver_name == "llvmpipe" || lavapipe_width(d) > 0;
        any_lavapipe |= lavapipe;
        if (lavapipe && !widths.empty())
            for (int wd : widths) jobs.push_back({at_width(d, wd), wd, ""});
        else
            jobs.push_back({d, 0, ""});
    }
    if (!widths.empty() && !any_lavapipe)
        throw Error("--lavapipe-widths: no lavapipe (llvmpipe) device among the Vulkan devices of this environment");
    // Two identical devices (two GPUs of one model) would give their configurations one key, and
    // --compare matches configurations by key: such jobs' keys get " [device I]" (the index of
    // offnet devices), which stays the same from run to run while the machine does.
    for (DeviceJob& job : jobs)
        for (const DeviceJob& other : jobs)
            if (&other != &job && configuration_key(other.device, "") == configuration_key(job.device, ""))
                job.key_suffix = " [device " + std::to_string(job.device.index) + "]";
    return jobs;
}

std::vector<std::string> child_command(const Args& args, const DeviceJob& job, int w, int h, const std::string& stem) {
    std::vector<std::string> child{"validate",
                                   "--device",
                                   std::to_string(job.device.index),
                                   "--size",
                                   std::to_string(w) + "x" + std::to_string(h),
                                   "--storages",
                                   args.get("storages", "auto"),
                                   "--json",
                                   stem + ".json",
                                   "--quiet"};
    for (const char* f : {"weights", "models", "variant", "seed", "data", "split"})
        if (args.has(f)) child.insert(child.end(), {std::string("--") + f, args.get(f)});
    if (!args.has("weights") && !args.has("models") && !args.has("variant"))
        child.insert(child.end(), {"--models", kEveryNetwork});
    return child;
}

// A child's configurations, under this run's key suffix and width, with the child's seconds.
void add_child_configurations(Json& report, Json& sub, const DeviceJob& job, double seconds) {
    if (report["frame"].is_null()) report["frame"] = sub["frame"];
    if (report["models"].is_null()) report["models"] = sub["models"];
    for (Json c : sub["configurations"]) {
        c["key"] = c["key"].get<std::string>() + job.key_suffix;
        c["seconds"] = seconds;
        if (job.width) c["lavapipe_width"] = job.width;
        report["configurations"].push_back(c);
    }
}

// A child that left no report: one failed configuration per storage it would have had (the
// parent's view of the device), with why and the tail of its log.
void add_failed_configurations(Json& report, const Args& args, const DeviceJob& job, const ChildResult& r,
                               double timeout, const std::string& problem, const std::string& stem) {
    const std::string status = r.timed_out ? "timeout" : r.signal ? "crashed" : "error";
    const std::string why = r.timed_out ? "killed after " + std::to_string(int(timeout)) + " s"
                            : r.signal  ? "ended by signal " + std::to_string(r.signal)
                                        : "exit code " + std::to_string(r.exit_code);
    std::vector<std::string> kinds{"fp32"};
    try {
        kinds = storages(args, job.device, "auto");
    } catch (const Error&) {  // fp16 asked of a device without it: the child failed on that
    }
    for (const std::string& k : kinds) {
        Json c = configuration_json(job.device, k);
        c["key"] = c["key"].get<std::string>() + job.key_suffix;
        c["status"] = status;
        c["error"] =
            why + (problem.empty() ? "" : "; " + problem) + "; log " + stem + ".log: " + tail_of(stem + ".log", 4);
        c["seconds"] = r.seconds;
        if (job.width) c["lavapipe_width"] = job.width;
        report["configurations"].push_back(c);
    }
}

// The table of configurations; whether every one ran and passed.
bool print_configurations(const Json& report, int w, int h) {
    bool passed = true;
    std::printf("offnet validate --all-devices: networks at %dx%d\n", w, h);
    // One child process runs every storage of its device and width: its seconds are the run's, so
    // they are shown on its first row only (the JSON keeps them on each configuration).
    std::printf("  %-36s %-8s %6s %7s %8s  %s\n", "configuration", "status", "cells", "failing", "seconds", "driver");
    std::string previous_run;
    for (const Json& c : report["configurations"]) {
        size_t failing = 0;
        for (const Json& cell : c["cells"]) failing += !cell["passed"].get<bool>();
        passed = passed && c["status"] == "ok";
        // A child's report need not name its device's index or driver (json_field: blank then).
        const Json& device = json_field(c, "device");
        const Json& driver = json_field(device, "driver");
        const std::string run = json_field(device, "index").dump() + "/" + json_field(c, "lavapipe_width").dump();
        char seconds[32] = "";
        if (run != previous_run && c["seconds"].is_number())
            std::snprintf(seconds, sizeof seconds, "%.1f", c["seconds"].get<double>());
        previous_run = run;
        std::printf("  %-36s %-8s %6zu %7zu %8s  %s\n", printable(c["key"].get<std::string>()).c_str(),
                    c["status"].get<std::string>().c_str(), c["cells"].size(), failing, seconds,
                    driver.is_string() ? driver.get<std::string>().c_str() : "");
        if (c["error"].is_string()) std::printf("      %s\n", c["error"].get<std::string>().c_str());
    }
    return passed;
}

int run_all_devices(const Args& args) {
    if (!args.positional().empty())
        throw UsageError("unexpected argument '" + args.positional()[0] + "' (only --compare takes two reports)");
    if (args.has("device")) throw UsageError("--all-devices runs every device: not with --device");
    const std::vector<int> widths = lavapipe_widths_of(args);
    int w = 1280, h = 704;  // the networks' real shapes
    args.get_size("size", w, h);
    check_child_flags(args);
    const double timeout = args.get_double("timeout-s", 7200);
    if (timeout < 0) throw UsageError("--timeout-s: expected seconds >= 0 (0: no limit)");
    const std::vector<DeviceInfo> devices = list_devices();
    if (devices.empty()) throw Error("validate --all-devices: no Vulkan device (offnet devices lists none)");
    const std::vector<DeviceJob> jobs = plan_device_jobs(devices, widths);

    char tmpl[] = "/tmp/offnet-validate-XXXXXX";
    const char* tmp_c = mkdtemp(tmpl);
    if (!tmp_c) throw Error("cannot create a temporary folder under /tmp for the configurations' reports");
    const std::string tmp = tmp_c;
    bool keep_logs = false;
    // The children's reports and logs go when this returns or throws (Ctrl-C, a full disk), unless a
    // configuration failed to run: then its log is kept and named in the report.
    struct RemoveUnlessKept {
        const std::string& dir;
        const bool& keep;
        ~RemoveUnlessKept() {
            std::error_code ec;
            if (!keep) std::filesystem::remove_all(dir, ec);
        }
    } cleanup{tmp, keep_logs};

    Json report = report_base(kPortabilitySchema);
    report["network_size"] = Json::array({w, h});
    report["frame"] = nullptr;
    report["models"] = nullptr;
    report["lavapipe_widths"] = widths.empty() ? Json(nullptr) : Json(widths);
    report["configurations"] = Json::array();
    for (size_t j = 0; j < jobs.size(); ++j) {
        const DeviceJob& job = jobs[j];
        const std::string stem = tmp + "/configuration" + std::to_string(j);
        std::vector<std::pair<std::string, std::string>> env;
        if (job.width) env.emplace_back("LP_NATIVE_VECTOR_WIDTH", std::to_string(job.width));
        note("validate: configuration %zu of %zu: [%d] %s%s\n", j + 1, jobs.size(), job.device.index,
             job.device.name.c_str(),
             job.width ? (" at LP_NATIVE_VECTOR_WIDTH=" + std::to_string(job.width)).c_str() : "");
        const ChildResult r = run_self(child_command(args, job, w, h, stem), env, stem + ".log", timeout);
        throw_if_interrupted();
        Json sub;
        std::string problem;
        try {
            if (r.exit_code == 0 || r.exit_code == 1) sub = read_portability_report(stem + ".json");
        } catch (const Error& e) {
            problem = e.what();
        }
        if (!sub.is_null()) {
            add_child_configurations(report, sub, job, r.seconds);
        } else {
            keep_logs = true;
            add_failed_configurations(report, args, job, r, timeout, problem, stem);
        }
    }
    const bool passed = print_configurations(report, w, h);
    report["passed"] = passed;
    write_outputs(args, report);
    std::printf("validate: %s\n", passed ? "every configuration within tolerance"
                                         : "some configurations FAILED or did not run (see above)");
    return passed ? 0 : 1;
}

int run_compare(const Args& args) {
    const auto& files = args.positional();
    if (files.size() != 2) throw UsageError("--compare takes two reports: offnet validate --compare OLD.json NEW.json");
    CompareThresholds t;
    t.error_factor = args.get_double("error-factor", t.error_factor);
    t.time_ratio = args.get_double("time-ratio", t.time_ratio);
    if (t.error_factor <= 1) throw UsageError("--error-factor: expected a factor > 1");
    if (t.time_ratio <= 1) throw UsageError("--time-ratio: expected a ratio > 1");
    Json old_report, new_report;
    try {
        old_report = read_portability_report(files[0]);
        new_report = read_portability_report(files[1]);
    } catch (const Error& e) {
        // Exit 2, not 1: 1 means an accuracy regression.
        throw UsageError(std::string("cannot compare: ") + e.what());
    }
    Json out;
    int regressions = 0;
    try {
        const ComparePairing pairing = args.has("across-drivers") ? ComparePairing::by_storage : ComparePairing::by_key;
        regressions = compare_portability_reports(old_report, new_report, t, pairing, out);
    } catch (const UsageError& e) {
        throw UsageError("cannot compare " + files[0] + " and " + files[1] + ": " + e.what());
    }
    out["old"] = files[0];
    out["new"] = files[1];
    std::printf("validate --compare %s (OLD) %s (NEW): %d cells compared; errors that grew more than x%g count "
                "above %g%% of their tolerance, times are listed beyond x%g\n",
                files[0].c_str(), files[1].c_str(), out["compared_cells"].get<int>(), t.error_factor,
                t.margin_floor * 100, t.time_ratio);
    for (const bool regression : {true, false})
        for (const Json& c : out["changes"]) {
            if (c["regression"] != regression) continue;
            // Names and errors come from the reports' text: escaped, so none can forge a line.
            std::printf("  %-10s %-26s %-28s %s  %s\n", regression ? "REGRESSION" : "change",
                        printable(c["configuration"].get<std::string>()).c_str(),
                        printable(c["kind"].get<std::string>()).c_str(),
                        printable(c["cell"].get<std::string>()).c_str(),
                        printable(c["detail"].get<std::string>()).c_str());
        }
    if (args.has("json")) write_json_report(args.get("json"), out);
    if (regressions) {
        std::printf("validate --compare: %d accuracy regression%s\n", regressions, regressions == 1 ? "" : "s");
        return 1;
    }
    std::printf("validate --compare: no accuracy regression (%zu other changes)\n", out["changes"].size());
    return 0;
}

}  // namespace

int run_validate(const Args& args) {
    if (args.has("html")) require_output_location(args.get("html"), "--html");
    if (args.has("compare")) {
        // Every flag of a device run is refused rather than ignored: a user who adds --storages or
        // --data to a comparison expects it to mean something, and it cannot.
        for (const char* f : {"all-devices", "device", "weights", "models", "variant", "seed", "data", "split", "size",
                              "storages", "lavapipe-widths", "timeout-s", "html"})
            if (args.has(f)) throw UsageError(std::string("--compare reads two reports: --") + f + " does not apply");
        return run_compare(args);
    }
    for (const char* f : {"error-factor", "time-ratio", "across-drivers"})
        if (args.has(f)) throw UsageError(std::string("--") + f + " goes with --compare");
    if (args.has("all-devices")) return run_all_devices(args);
    if (args.has("timeout-s")) throw UsageError("--timeout-s goes with --all-devices");
    return run_one_device(args);
}

}  // namespace offnet::cli
