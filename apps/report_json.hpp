// The JSON every subcommand writes, through one library (nlohmann-json): each report starts with
// its schema ("offnet-<kind>/<version>"), the tool (version, git revision) and, where a device
// ran, the device; absent values are null, never a sentinel such as -1.
#pragma once
#include <string>

#include <nlohmann/json.hpp>

#include "offnet/device.hpp"

namespace offnet::cli {

using Json = nlohmann::ordered_json;

Json tool_json();                       // {"name": "offnet", "version": ..., "revision": ...}
Json device_json(const DeviceInfo& d);  // every field of DeviceInfo
std::string cpu_model();                // /proc/cpuinfo's "model name", "" when unknown
std::string cpu_features();             // "family F model M, avx2 fma avx512f ...", "" when unknown
// "" unless `d` is lavapipe running more 32-bit lanes a vector than this CPU's float registers
// hold (LP_NATIVE_VECTOR_WIDTH=512 on an AVX2 CPU); then a note saying so and the faster width.
std::string lavapipe_width_note(const DeviceInfo& d);
// Reads OFFNET_CPUINFO's file now, where the variable is set, so that a bad stand-in is an error
// whatever the command and the device (otherwise it is read only once a lavapipe device or a
// report asks for the CPU).
void check_cpuinfo_stand_in();
Json report_base(const std::string& schema);  // {"schema": schema, "tool": tool_json(), "cpu": cpu_model()}
// Writes `report` (indented, with a final newline) atomically to `path`.
void write_json_report(const std::string& path, const Json& report);

}  // namespace offnet::cli
