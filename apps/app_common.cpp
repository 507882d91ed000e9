#include "app_common.hpp"

#include "frames.hpp"

#include <filesystem>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/model.hpp"
#include "offnet/network.hpp"

namespace offnet::cli {

const std::vector<ModelInfo>& every_architecture() {
    static const std::vector<ModelInfo> rows = [] {
        std::vector<ModelInfo> out;
        for (const std::string& a : known_architectures()) out.push_back(architecture_info(a));
        return out;
    }();
    return rows;
}

std::string architecture_name(const std::string& name, const std::string& flag) {
    std::vector<std::string> short_names;
    for (const ModelInfo& m : every_architecture()) {
        if (name == m.short_name || name == m.architecture) return m.architecture;
        short_names.push_back(m.short_name);
    }
    const std::string near = closest_name(name, short_names);
    throw UsageError(flag + " " + name + ": expected one of " + architecture_placeholder() +
                     (near.empty() ? "" : " (did you mean '" + near + "'?)"));
}

std::string short_names(const std::string& separator) {
    std::string s;
    for (const ModelInfo& m : every_architecture()) s += (s.empty() ? "" : separator) + m.short_name;
    return s;
}

const char* architecture_placeholder() {
    static const std::string list = short_names("|");
    return list.c_str();
}

const char* models_taking(SecondInput input) {
    static const auto lists = [] {
        std::map<SecondInput, std::string> by_input;
        for (const ModelInfo& m : every_architecture()) {
            std::string& s = by_input[m.second_input];
            s += (s.empty() ? "" : ", ") + m.short_name;
        }
        return by_input;
    }();
    const auto it = lists.find(input);
    return it == lists.end() ? "none" : it->second.c_str();
}

const std::string& network_size_rule() {
    static const std::string rule = [] {
        std::map<int, std::vector<std::string>> by_multiple;
        for (const ModelInfo& m : every_architecture()) by_multiple[m.size_multiple].push_back(m.short_name);
        // The multiple most models take, then each other one with the models that take it.
        const auto most = std::max_element(by_multiple.begin(), by_multiple.end(), [](const auto& a, const auto& b) {
            return a.second.size() < b.second.size();
        });
        std::string text = "multiples of " + std::to_string(most->first);
        std::string others;
        for (const auto& [multiple, names] : by_multiple) {
            if (multiple == most->first) continue;
            std::string who;
            for (const std::string& n : names) who += (who.empty() ? "" : ", ") + n;
            others += (others.empty() ? "" : "; ") + std::to_string(multiple) + " for " + who;
        }
        if (!others.empty()) text += " (" + others + ")";
        return text;
    }();
    return rule;
}

void check_size_flag(const ModelInfo& info, int width, int height) {
    try {
        info.check_size(width, height);
    } catch (const Error& e) {
        throw UsageError(std::string("--size: ") + e.what());
    }
}

StateDict load_checked_checkpoint(const std::string& path, const std::function<void(const ModelInfo&)>& check) {
    return load_checkpoint(path, [&](const StateDict& shapes) {
        const ModelInfo info = identify_model(shapes);
        if (check) check(info);
    });
}

StateDict load_weights(const Args& args, bool allow_random, const std::function<void(const ModelInfo&)>& check) {
    // The architecture (and `check`) on the entries' shapes, before their data is copied.
    if (args.has("weights") && args.has("variant"))
        throw UsageError("--weights and --variant exclude each other (a checkpoint, or random weights)");
    if (args.has("weights")) {
        Phase loading("loading " + args.get("weights"));
        StateDict state = load_checked_checkpoint(args.get("weights"), check);
        loading.done(identify_model(state).name);
        return state;
    }
    if (!allow_random)
        throw UsageError("missing required flag --weights (or --variant ARCH for random weights, to try the tool)");
    // --variant: an OFF-Net encoder size (b1..b5) or an architecture of known_architectures().
    const std::string arch = architecture_name(args.get("variant", "b2"), "--variant");
    if (check) check(architecture_info(arch));
    Phase making("making random weights for " + arch);
    StateDict state = random_model_state(arch, static_cast<uint32_t>(args.get_int("seed", 0, 0, 2147483647)));
    making.done();
    note("note: random weights (%s, seed %d): the masks they make mean nothing\n", arch.c_str(),
         args.get_int("seed", 0, 0, 2147483647));
    return state;
}

std::string weights_identity(const Args& args) {
    if (args.has("weights")) return sha256_file(args.get("weights"));
    return "random " + architecture_name(args.get("variant", "b2"), "--variant") + " seed " +
           std::to_string(args.get_int("seed", 0, 0, 2147483647));
}

bool wants_cpu(const Args& args) {
    // --cpu (depth, normals, infer, eval) is --device cpu; with --device naming a device, a contradiction.
    if (args.has("cpu") && args.has("device") && args.get("device") != "cpu")
        throw UsageError("--cpu runs the CPU reference: not with --device " + args.get("device"));
    return args.get("device") == "cpu" || args.has("cpu");
}

// The kernel tuning switches for benchmarks and tests (offnet::KernelTuning; the library reads no
// environment for them): OFFNET_LINEAR_BLOCK=RxC, OFFNET_ATTENTION_QUERIES=Q, OFFNET_PERTURB=linear|unpool-error,
// OFFNET_GEMM_FORMULATION=mul-add|subgroup-a, OFFNET_CONV3X3=direct|winograd23|winograd43.
KernelTuning kernel_tuning_from_environment() {
    KernelTuning t;
    // Each value is one of those the shaders are built for (shaders/variants.txt), compared as
    // text: no sign, no wrap-around, no rounding to a neighbour.
    if (const char* v = std::getenv("OFFNET_LINEAR_BLOCK"); v && *v) {
        const std::string block = v;
        const std::vector<std::string> built = {"8x2", "4x4", "8x4", "16x2", "16x4"};
        if (std::find(built.begin(), built.end(), block) == built.end())
            throw UsageError("OFFNET_LINEAR_BLOCK='" + printable(block) +
                             "': expected a ROWSxCOL4 block the shaders are built for: 8x2, 4x4, 8x4, 16x2 or 16x4");
        t.gemm_block_rows = static_cast<uint32_t>(std::stoul(block.substr(0, block.find('x'))));
        t.gemm_block_col4 = static_cast<uint32_t>(std::stoul(block.substr(block.find('x') + 1)));
    }
    if (const char* v = std::getenv("OFFNET_ATTENTION_QUERIES"); v && *v) {
        const std::string q = v;
        if (q != "1" && q != "4" && q != "8" && q != "16")
            throw UsageError("OFFNET_ATTENTION_QUERIES='" + printable(q) +
                             "': expected 1, 4, 8 or 16 query rows an invocation");
        t.attention_queries = static_cast<uint32_t>(std::stoul(q));
    }
    if (const char* v = std::getenv("OFFNET_GEMM_FORMULATION"); v && *v) {
        if (std::string(v) != "mul-add" && std::string(v) != "subgroup-a")
            throw UsageError(std::string("OFFNET_GEMM_FORMULATION='") + v + "': expected mul-add or subgroup-a");
        t.gemm_formulation = v;
    }
    if (const char* v = std::getenv("OFFNET_CONV3X3"); v && *v) {
        if (std::string(v) != "direct" && std::string(v) != "winograd23" && std::string(v) != "winograd43")
            throw UsageError("OFFNET_CONV3X3='" + printable(v) + "': expected direct, winograd23 or winograd43");
        t.conv3x3 = v;
    }
    if (const char* v = std::getenv("OFFNET_PERTURB"); v && *v) {
        if (std::string(v) != "linear" && std::string(v) != "unpool-error")
            throw UsageError(std::string("OFFNET_PERTURB='") + v + "': expected linear or unpool-error");
        t.perturb = v;
    }
    return t;
}

DeviceOptions device_options(const Args& args) {
    DeviceOptions opt;
    opt.selector = args.get("device");
    // The callers that can run the CPU reference check wants_cpu() first; the rest need a device.
    if (opt.selector == "cpu")
        throw UsageError("--device cpu: this runs on a Vulkan device (see offnet devices), not the CPU reference");
    opt.tuning = kernel_tuning_from_environment();
    return opt;
}

std::string repo_dir() {
    if (const char* h = std::getenv("OFFNET_HOME")) return h;
    // An installed tool (cmake --install, the .deb) finds its data beside itself:
    // <prefix>/bin/offnet -> <prefix>/share/offnet/{data,scripts}, wherever the prefix was moved.
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const std::filesystem::path installed = exe.parent_path().parent_path() / "share" / "offnet";
        if (std::filesystem::is_directory(installed / "data", ec)) return installed.string();
    }
    // The build tree: the source tree it was built from.
    return OFFNET_SOURCE_DIR;
}

FrameResults run_frame_pipeline(const Args& args, const FrameConfig& config, const FrameInputs& inputs,
                                std::string& where) {
    if (wants_cpu(args)) {
        where = "CPU reference";
        return CpuFramePipeline(config).run(inputs);
    }
    Engine engine(device_options(args));
    describe_device(engine.device());
    where = engine.device().name;
    return FramePipeline(engine, config).run(inputs);
}

void describe_device(const DeviceInfo& d) {
    detail("device [%d] %s (%s, %s, Vulkan %s): subgroup %u, shared memory %u B, storage buffer range %llu B%s\n",
           d.index, d.name.c_str(), d.type.c_str(), d.driver.c_str(), d.api_version.c_str(), d.subgroup_size,
           d.max_shared_memory_bytes, static_cast<unsigned long long>(d.max_storage_buffer_range),
           d.fp16_storage ? ", fp16 storage" : "");
}

FlagSpec device_flag() {
    return {"device", "DEV", "Vulkan device: index or name substring (offnet devices), or cpu for the CPU reference"};
}
FlagSpec vulkan_device_flag() { return {"device", "DEV", "Vulkan device: index or name substring (offnet devices)"}; }
FlagSpec json_flag() { return {"json", "FILE", "also write the figures as JSON to FILE"}; }

}  // namespace offnet::cli
