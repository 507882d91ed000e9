#include "portability_report.hpp"

#include <cmath>
#include <regex>

#include "eval_report.hpp"
#include "offnet/error.hpp"

namespace offnet::cli {

int lavapipe_width(const DeviceInfo& device) {
    static const std::regex bits(R"(llvmpipe.*\b(\d+) bits\))");
    std::smatch m;
    return std::regex_search(device.name, m, bits) ? std::stoi(m[1].str()) : 0;
}

std::string configuration_key(const DeviceInfo& device, const std::string& storage) {
    std::string name = device.name;
    if (const size_t paren = name.find(" ("); paren != std::string::npos) name.resize(paren);
    const int width = lavapipe_width(device);
    return name + (width ? " w" + std::to_string(width) : "") + " " + storage;
}

Json configuration_json(const DeviceInfo& device, const std::string& storage) {
    const int width = lavapipe_width(device);
    return {{"key", configuration_key(device, storage)},
            {"storage", storage},
            {"lavapipe_width", width ? Json(width) : Json(nullptr)},
            {"device", device_json(device)},
            {"status", "ok"},
            {"error", nullptr},
            {"seconds", nullptr},
            {"cells", Json::array()}};
}

namespace {
// Non-finite figures (a NaN where the reference has a number) are null in JSON; they read back
// as infinity, the error they stand for.
Json figure(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
}  // namespace

Json cell_json(const std::string& model, const ValidationRow& r) {
    return {{"model", model},
            {"op", r.name},
            {"max_abs", figure(r.max_abs)},
            {"max_rel", figure(r.max_rel)},
            {"nmse", figure(r.nmse)},
            {"margin", figure(r.margin)},
            {"tolerance", r.tolerance.empty() ? Json(nullptr) : Json(r.tolerance)},
            {"tol_abs", r.tol_abs},
            {"tol_rel", r.tol_rel},
            {"tol_nmse", r.tol_nmse},
            {"violations", r.violations},
            {"passed", r.passed},
            {"variant", r.variant.empty() ? Json(nullptr) : Json(r.variant)},
            {"device_ms", r.device_ms >= 0 ? Json(r.device_ms) : Json(nullptr)}};
}

const Json& json_field(const Json& j, const char* key) {
    static const Json missing;
    return j.is_object() && j.contains(key) ? j[key] : missing;
}

bool is_did_not_run(const Json& cell) { return cell["op"] == kDidNotRunOp; }

Json read_portability_report(const std::string& path) {
    return portability_report_from_json(read_json_file(path, "portability report"), "portability report " + path);
}

Json portability_report_from_json(Json r, const std::string& source) {
    const auto bad = [&](const std::string& what) { return Error(source + ": " + what); };
    if (!r.is_object() || !r.contains("schema") || r["schema"] != kPortabilitySchema)
        throw bad(std::string("expected schema \"") + kPortabilitySchema + "\" (a report of offnet validate --json)");
    if (!r.contains("network_size") || !r["network_size"].is_array() || r["network_size"].size() != 2)
        throw bad("\"network_size\": expected [width, height]");
    for (const Json& side : r["network_size"])
        if (integer_value<int>(side, source + ": \"network_size\"") < 0)
            throw bad("\"network_size\": expected [width, height], not negative");
    if (!r.contains("configurations") || !r["configurations"].is_array())
        throw bad("\"configurations\": expected an array");
    const auto number_or_null = [](const Json& j) { return j.is_number() || j.is_null(); };
    for (size_t i = 0; i < r["configurations"].size(); ++i) {
        const Json& c = r["configurations"][i];
        const std::string where = "configurations[" + std::to_string(i) + "]";
        if (!c.is_object() || !c.contains("key") || !c["key"].is_string()) throw bad(where + ": expected a \"key\"");
        if (!c.contains("status") || !c["status"].is_string()) throw bad(where + ": expected a \"status\"");
        if (!c.contains("storage") || !c["storage"].is_string()) throw bad(where + ": expected a \"storage\"");
        if (!c.contains("error") || !(c["error"].is_string() || c["error"].is_null()))
            throw bad(where + ": expected \"error\", a string or null");
        if (!c.contains("seconds") || !number_or_null(c["seconds"]))
            throw bad(where + ": expected \"seconds\", a number or null");
        if (!c.contains("device") || !c["device"].is_object()) throw bad(where + ": expected \"device\", an object");
        if (!c.contains("cells") || !c["cells"].is_array()) throw bad(where + ": expected \"cells\", an array");
        for (size_t k = 0; k < c["cells"].size(); ++k) {
            const Json& cell = c["cells"][k];
            const std::string cw = where + ".cells[" + std::to_string(k) + "]";
            if (!cell.is_object() || !cell.contains("model") || !cell["model"].is_string() || !cell.contains("op") ||
                !cell["op"].is_string())
                throw bad(cw + ": expected \"model\" and \"op\" strings");
            if (!cell.contains("passed") || !cell["passed"].is_boolean()) throw bad(cw + ": expected \"passed\"");
            for (const char* f : {"max_abs", "nmse", "margin", "device_ms"})
                if (!cell.contains(f) || !number_or_null(cell[f]))
                    throw bad(cw + ": expected \"" + f + "\", a number or null");
        }
    }
    return r;
}

}  // namespace offnet::cli
