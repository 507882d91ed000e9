// The portability report of `offnet validate` (schema offnet-portability/1): one configuration per
// device x lavapipe vector width x storage, each a list of cells (one per sensor stage and network
// op: errors against the CPU reference, tolerance, verdict, shader variant, device time). Written
// as JSON (--json) and as one self-contained HTML page (--html); two reports compare with
// `validate --compare`.
#pragma once
#include <string>
#include <vector>

#include "offnet/device.hpp"
#include "offnet/validation.hpp"
#include "report_json.hpp"

namespace offnet::cli {

inline constexpr const char* kPortabilitySchema = "offnet-portability/1";

// What a configuration is called across reports: the device name without its parenthesised
// details (driver and LLVM versions), lavapipe's vector width, and the storage, e.g.
// "llvmpipe w256 fp32". Two reports' configurations with the same key are compared.
std::string configuration_key(const DeviceInfo& device, const std::string& storage);
int lavapipe_width(const DeviceInfo& device);  // the "N bits" of a llvmpipe device name, 0 otherwise

// One configuration object: {key, storage, lavapipe_width, device, status, error, seconds, cells}.
Json configuration_json(const DeviceInfo& device, const std::string& storage);
// One cell: model ("sensor" for the frame stages), op, errors, tolerance, verdict, variant, time.
Json cell_json(const std::string& model, const ValidationRow& row);
// The op of the one failing cell, with null figures, that stands in for a part (the sensor
// pipeline, or a network in one storage) that threw instead of running; its error is in the
// configuration's "error". The page shows it as "did not run" and --compare as one change.
inline constexpr const char* kDidNotRunOp = "(did not run)";
bool is_did_not_run(const Json& cell);
// j[key], or null where j is no object or lacks it: for the fields a report may leave out (a const
// lookup of a missing key is undefined behaviour in nlohmann::json).
const Json& json_field(const Json& j, const char* key);

// A report read back (an Error naming `path` and the field for another schema or a malformed one).
Json read_portability_report(const std::string& path);
// The same checks on a parsed report; errors name `source`. Every field that --compare, the page
// and --all-devices read is there with its type once this returns.
Json portability_report_from_json(Json report, const std::string& source);

// The HTML page: a matrix of ops by configuration, each cell coloured by its margin to tolerance,
// the failing cells listed first, sortable by any column; no external resources.
std::string portability_html(const Json& report);

struct CompareThresholds {
    double error_factor = 10;     // an error (max abs or NMSE) that grew by more than this ...
    double margin_floor = 0.01;   // ... to above this share of its tolerance is an accuracy regression
    double time_ratio = 2;        // a time that moved by more than this ratio is listed
    double time_floor_ms = 0.05;  // times both below this are timer noise, not compared
};

// How the configurations of two reports pair up: by key (one machine, two runs or two builds),
// or by storage alone (two drivers: lavapipe against SwiftShader).
enum class ComparePairing { by_key, by_storage };

// Lists every cell whose verdict changed, whose error grew past the thresholds, or whose time moved,
// and configurations or cells present in only one report. Returns the number of accuracy
// regressions (pass -> fail, error growth, a cell or configuration that ran before and not now);
// `out` gets the same as JSON.
int compare_portability_reports(const Json& old_report, const Json& new_report, const CompareThresholds& t,
                                ComparePairing pairing, Json& out);

}  // namespace offnet::cli
