#include "report_json.hpp"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "offnet/file_io.hpp"
#include "offnet_git_revision.h"  // generated at build time (cmake/git_revision.cmake)

namespace offnet::cli {

Json tool_json() { return {{"name", "offnet"}, {"version", OFFNET_VERSION}, {"revision", OFFNET_GIT_REVISION}}; }

Json device_json(const DeviceInfo& d) {
    return {{"index", d.index},
            {"name", d.name},
            {"type", d.type},
            {"driver", d.driver},
            {"driver_name", d.driver_name},
            {"driver_info", d.driver_info},
            {"driver_version", d.driver_version},
            {"api_version", d.api_version},
            {"vendor_id", d.vendor_id},
            {"device_id", d.device_id},
            {"subgroup_size", d.subgroup_size},
            {"max_shared_memory_bytes", d.max_shared_memory_bytes},
            {"max_storage_buffer_range", d.max_storage_buffer_range},
            {"max_workgroup_invocations", d.max_workgroup_invocations},
            {"max_texel_buffer_elements", d.max_texel_buffer_elements},
            {"timestamps", d.timestamps},
            {"fp16_arithmetic", d.fp16_arithmetic},
            {"fp16_storage", d.fp16_storage},
            {"int64", d.int64},
            {"limits", d.limits},
            {"max_push_constants_bytes", d.max_push_constants_bytes},
            {"max_per_stage_storage_buffers", d.max_per_stage_storage_buffers}};
}

namespace {

// The first processor's "key : value" lines of /proc/cpuinfo (keys without their padding), read
// once a process: bench prints three lines from them. OFFNET_CPUINFO=FILE reads FILE instead, so
// that tests can check the width note for a CPU other than the one they run on.
const std::map<std::string, std::string>& first_cpu_fields() {
    static const std::map<std::string, std::string> fields = [] {
        std::map<std::string, std::string> out;
        const char* override_path = std::getenv("OFFNET_CPUINFO");
        const bool overridden = override_path && *override_path;
        if (overridden) {
            // A regular file of a sane size: a FIFO would block and /dev/zero never end.
            const uint64_t size = require_input_file(override_path, "OFFNET_CPUINFO file");
            if (size > (uint64_t(1) << 20))
                throw Error(std::string("OFFNET_CPUINFO=") + printable(override_path) + ": " + std::to_string(size) +
                            " bytes, more than the 1 MiB a /proc/cpuinfo stand-in may have");
        }
        std::ifstream in(overridden ? override_path : "/proc/cpuinfo");
        if (overridden && !in)
            throw Error(std::string("OFFNET_CPUINFO=") + printable(override_path) +
                        ": cannot read that file (it stands in for /proc/cpuinfo)");
        for (std::string line; std::getline(in, line);) {
            const size_t colon = line.find(':');
            if (colon == std::string::npos) {
                if (!out.empty()) break;  // the blank line after the first processor's block
                continue;
            }
            std::string key = line.substr(0, colon);
            key.erase(key.find_last_not_of(" \t") + 1);
            const size_t start = line.find_first_not_of(" \t", colon + 1);
            out.emplace(key, start == std::string::npos ? "" : line.substr(start));
        }
        return out;
    }();
    return fields;
}

// The x86 "flags" words in /proc/cpuinfo's order; empty where there is no such line (another
// architecture).
std::vector<std::string> cpu_flags() {
    std::vector<std::string> flags;
    const auto& fields = first_cpu_fields();
    if (const auto it = fields.find("flags"); it != fields.end()) {
        std::istringstream words(it->second);
        for (std::string w; words >> w;) flags.push_back(w);
    }
    return flags;
}

}  // namespace

std::string cpu_model() {
    const auto& fields = first_cpu_fields();
    const auto it = fields.find("model name");
    return it == fields.end() ? "" : it->second;
}

std::string cpu_features() {
    // The facts that decide lavapipe's code and speed (docs/lavapipe-performance.md: the same
    // build runs at very different ratios on Zen 5 and Skylake-class Xeons): family/model and the
    // SIMD flags LLVM's x86 backend uses, in /proc/cpuinfo's order.
    static const std::set<std::string> wanted = {"sse4_2",      "avx",         "avx2",     "fma",      "f16c",
                                                 "avx512f",     "avx512dq",    "avx512bw", "avx512vl", "avx512_vnni",
                                                 "avx512_bf16", "avx512_fp16", "amx_tile", "avx_vnni"};
    const auto& fields = first_cpu_fields();
    const auto field = [&](const char* key) {
        const auto it = fields.find(key);
        return it == fields.end() ? std::string() : it->second;
    };
    const std::string family = field("cpu family"), model = field("model");
    std::string flags;
    if (fields.count("flags")) {
        for (const std::string& w : cpu_flags())
            if (wanted.count(w)) flags += (flags.empty() ? "" : " ") + w;
        if (flags.empty()) flags = "(no AVX)";
    }
    if (family.empty() && flags.empty()) return "";
    return "family " + (family.empty() ? "?" : family) + " model " + (model.empty() ? "?" : model) + ", " + flags;
}

void check_cpuinfo_stand_in() {
    const char* path = std::getenv("OFFNET_CPUINFO");
    if (path && *path) (void)first_cpu_fields();
}

std::string lavapipe_width_note(const DeviceInfo& d) {
    if (d.driver_name != "llvmpipe" || d.subgroup_size == 0) return "";
    const std::vector<std::string> flags = cpu_flags();
    if (flags.empty()) return "";  // not x86 (or no /proc/cpuinfo): the registers are not known
    const auto has = [&](const char* f) { return std::find(flags.begin(), flags.end(), f) != flags.end(); };
    const uint32_t cpu_bits = has("avx512f") ? 512 : has("avx") ? 256 : 128;
    const uint32_t lane_bits = d.subgroup_size * 32;
    if (lane_bits <= cpu_bits) return "";
    return "lavapipe runs " + std::to_string(d.subgroup_size) + " lanes (" + std::to_string(lane_bits) +
           " bits) a vector, wider than this CPU's " + std::to_string(cpu_bits) +
           "-bit registers, so LLVM splits every value: LP_NATIVE_VECTOR_WIDTH=" + std::to_string(cpu_bits) +
           " is faster (on an AVX2 Zen 3, 256 ran OFF-Net 1.4-1.6x and the GEMM 1.7x faster than 512: "
           "docs/lavapipe-performance.md)";
}

Json report_base(const std::string& schema) {
    const std::string cpu = cpu_model();
    const std::string features = cpu_features();
    return {{"schema", schema},
            {"tool", tool_json()},
            {"cpu", cpu.empty() ? Json(nullptr) : Json(cpu)},
            {"cpu_features", features.empty() ? Json(nullptr) : Json(features)}};
}

void write_json_report(const std::string& path, const Json& report) {
    // A path or a child's log line that is not UTF-8 is written with U+FFFD, not lost with the report.
    write_file_atomic(path, report.dump(2, ' ', false, Json::error_handler_t::replace) + "\n", "JSON report");
}

}  // namespace offnet::cli
