// validate --compare OLD NEW: the cells of two portability reports matched by configuration key
// and op, what changed between them, and which of the changes are accuracy regressions.
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <map>
#include <set>

#include "cli.hpp"
#include "offnet/error.hpp"
#include "portability_report.hpp"

namespace offnet::cli {
namespace {

double value(const Json& cell, const char* field) {
    const Json& v = cell.at(field);
    return v.is_null() ? INFINITY : v.get<double>();  // null: a non-finite figure
}

std::string cell_id(const Json& cell) { return cell["model"].get<std::string>() + "/" + cell["op"].get<std::string>(); }

std::string fmt(const char* format, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* format, ...) {
    char buf[256];
    va_list ap;
    va_start(ap, format);
    std::vsnprintf(buf, sizeof buf, format, ap);
    va_end(ap);
    return buf;
}

bool ran(const Json& config) { return config["status"] == "ok" || config["status"] == "failed"; }

// The models of a configuration that threw instead of running (their one kDidNotRunOp cell).
std::set<std::string> models_that_did_not_run(const Json& config) {
    std::set<std::string> out;
    for (const Json& c : config["cells"])
        if (is_did_not_run(c)) out.insert(c["model"].get<std::string>());
    return out;
}

}  // namespace

namespace {

// One change of a comparison; `regressions` counts those that are accuracy regressions.
struct ChangeList {
    Json& changes;
    int regressions = 0;
    int compared = 0;
    void add(const std::string& config, const std::string& cell, const std::string& kind, bool regression,
             const std::string& detail) {
        changes.push_back({{"configuration", config},
                           {"cell", cell},
                           {"kind", kind},
                           {"regression", regression},
                           {"detail", detail}});
        regressions += regression;
    }
};

// What changed from one configuration (OLD) to another (NEW), under `label`. Between two drivers an
// error that grew within its tolerance is listed, not a regression: a driver may round
// differently within the Vulkan precision rules the tolerances come from (lavapipe is exact where
// SwiftShader need not be); the verdict decides.
void compare_configuration(const Json& oc, const Json& nc, const std::string& label, const CompareThresholds& t,
                           bool across_drivers, ChangeList& list) {
    const auto add = [&](const std::string& cell, const std::string& kind, bool regression, const std::string& detail) {
        list.add(label, cell, kind, regression, detail);
    };
    if (ran(oc) && !ran(nc)) {
        const std::string why = nc.contains("error") && nc["error"].is_string() ? nc["error"].get<std::string>() : "";
        add("", "configuration did not run", true, "status " + nc["status"].get<std::string>() + ": " + why);
        return;
    }
    // A model that did not run in one report is one change, not one per op: a regression
    // (with NEW's error) when it ran in OLD and not in NEW, a listed change the other way.
    const std::set<std::string> old_skipped = models_that_did_not_run(oc), new_skipped = models_that_did_not_run(nc);
    for (const std::string& m : new_skipped) {
        if (old_skipped.count(m)) continue;
        bool ran_in_old = false;
        for (const Json& o : oc["cells"]) ran_in_old = ran_in_old || o["model"] == m;
        const std::string why = nc["error"].is_string() ? nc["error"].get<std::string>() : "";
        add(m + "/" + kDidNotRunOp, "network did not run", ran_in_old,
            (ran_in_old ? "ran in OLD; " : "not in OLD; ") + why);
    }
    for (const std::string& m : old_skipped)
        if (!new_skipped.count(m))
            add(m + "/" + kDidNotRunOp, "network runs again", false, "did not run in OLD, runs in NEW");
    const auto skipped = [&](const Json& cell) {
        const std::string m = cell["model"];
        return old_skipped.count(m) > 0 || new_skipped.count(m) > 0;
    };
    std::map<std::string, const Json*> new_cells;
    for (const Json& c : nc["cells"]) new_cells[cell_id(c)] = &c;
    std::set<std::string> old_ids;
    for (const Json& o : oc["cells"]) {
        if (skipped(o)) continue;
        const std::string id = cell_id(o);
        old_ids.insert(id);
        const auto ci = new_cells.find(id);
        if (ci == new_cells.end()) {
            add(id, "cell missing", true, "in OLD only: the op did not run");
            continue;
        }
        const Json& n = *ci->second;
        ++list.compared;
        const bool op = o["passed"], np = n["passed"];
        const double om = value(o, "margin"), nm = value(n, "margin");
        if (op && !np)
            add(id, "verdict pass -> FAIL", true, fmt("margin %.3g -> %.3g of tolerance", om, nm));
        else if (!op && np)
            add(id, "verdict FAIL -> pass", false, fmt("margin %.3g -> %.3g of tolerance", om, nm));
        else if (np)
            // A passing cell whose error grew by more than the factor to a share of its tolerance
            // that is no longer rounding noise.
            for (const char* f : {"max_abs", "nmse"}) {
                const double ov = value(o, f), nv = value(n, f);
                if (nv > t.error_factor * ov && nm > t.margin_floor) {
                    add(id, std::string(f) + " grew", !across_drivers,
                        fmt("%s %.3g -> %.3g (more than x%g), margin now %.3g of tolerance", f, ov, nv, t.error_factor,
                            nm));
                    break;
                }
            }
        if (!o["device_ms"].is_null() && !n["device_ms"].is_null()) {
            const double ot = o["device_ms"], nt = n["device_ms"];
            if (std::max(ot, nt) >= t.time_floor_ms && ot > 0 && nt > 0) {
                const double ratio = nt / ot;
                if (ratio > t.time_ratio)
                    add(id, "slower", false, fmt("%.3f -> %.3f ms (x%.2f)", ot, nt, ratio));
                else if (ratio < 1 / t.time_ratio)
                    add(id, "faster", false, fmt("%.3f -> %.3f ms (x%.2f)", ot, nt, ratio));
            }
        }
    }
    for (const Json& n : nc["cells"])
        if (!skipped(n) && !old_ids.count(cell_id(n))) add(cell_id(n), "cell new", false, "in NEW only");
}

// The same configuration in two runs: matched by key. A configuration that ran in OLD and is
// missing from NEW is a regression (a device or width lost).
void compare_by_key(const Json& old_report, const Json& new_report, const CompareThresholds& t, ChangeList& list) {
    std::map<std::string, const Json*> new_configs;
    for (const Json& c : new_report["configurations"]) new_configs[c["key"].get<std::string>()] = &c;
    std::set<std::string> seen;
    for (const Json& oc : old_report["configurations"]) {
        const std::string key = oc["key"];
        seen.insert(key);
        const auto it = new_configs.find(key);
        if (it == new_configs.end())
            list.add(key, "", "configuration missing", ran(oc), "in OLD only (a device or width not run this time)");
        else
            compare_configuration(oc, *it->second, key, t, false, list);
    }
    for (const Json& nc : new_report["configurations"])
        if (!seen.count(nc["key"].get<std::string>()))
            list.add(nc["key"], "", "configuration new", false, "in NEW only");
}

// Two drivers: every OLD configuration against every NEW one of the same storage (lavapipe at
// three widths against SwiftShader gives three pairs). A storage one driver lacks (SwiftShader has
// no fp16) is listed, not a regression: it says what the device offers, not what it computes.
void compare_by_storage(const Json& old_report, const Json& new_report, const CompareThresholds& t, ChangeList& list) {
    const auto storages_of = [](const Json& report) {
        std::set<std::string> s;
        for (const Json& c : report["configurations"]) s.insert(c["storage"].get<std::string>());
        return s;
    };
    const std::set<std::string> old_storages = storages_of(old_report), new_storages = storages_of(new_report);
    for (const Json& oc : old_report["configurations"]) {
        const std::string storage = oc["storage"];
        if (!new_storages.count(storage))
            list.add(oc["key"], "", "storage not in NEW", false, "no NEW configuration has " + storage + " storage");
        for (const Json& nc : new_report["configurations"])
            if (nc["storage"] == storage)
                compare_configuration(oc, nc, oc["key"].get<std::string>() + " -> " + nc["key"].get<std::string>(), t,
                                      true, list);
    }
    for (const Json& nc : new_report["configurations"])
        if (!old_storages.count(nc["storage"].get<std::string>()))
            list.add(nc["key"], "", "storage not in OLD", false,
                     "no OLD configuration has " + nc["storage"].get<std::string>() + " storage");
}

// A key or a cell twice in one report: which copy counts cannot be known, and comparing by the
// first would let a failing copy hide behind a passing one.
void require_unique_keys(const Json& report, const std::string& which) {
    std::set<std::string> keys;
    for (const Json& c : report["configurations"]) {
        const std::string key = c["key"];
        if (!keys.insert(key).second)
            throw UsageError(which + " report holds configuration '" + printable(key) + "' twice");
        std::set<std::string> cells;
        for (const Json& cell : c["cells"])
            if (!cells.insert(cell_id(cell)).second)
                throw UsageError(which + " report's configuration '" + printable(key) + "' holds cell '" +
                                 printable(cell_id(cell)) + "' twice");
    }
}

}  // namespace

int compare_portability_reports(const Json& old_report, const Json& new_report, const CompareThresholds& t,
                                ComparePairing pairing, Json& out) {
    if (old_report["network_size"] != new_report["network_size"])
        throw UsageError("the reports' networks ran at different sizes (" + old_report["network_size"].dump() +
                         " and " + new_report["network_size"].dump() + "): their cells have other shapes");
    require_unique_keys(old_report, "the OLD");
    require_unique_keys(new_report, "the NEW");
    out = {{"schema", "offnet-portability-compare/1"},
           {"pairing", pairing == ComparePairing::by_storage ? "storage" : "key"},
           {"thresholds",
            {{"error_factor", t.error_factor},
             {"margin_floor", t.margin_floor},
             {"time_ratio", t.time_ratio},
             {"time_floor_ms", t.time_floor_ms}}},
           {"changes", Json::array()},
           {"compared_cells", 0},
           {"regressions", 0}};
    ChangeList list{out["changes"]};
    if (pairing == ComparePairing::by_storage)
        compare_by_storage(old_report, new_report, t, list);
    else
        compare_by_key(old_report, new_report, t, list);
    out["compared_cells"] = list.compared;
    out["regressions"] = list.regressions;
    return list.regressions;
}

}  // namespace offnet::cli
