// Helpers shared by the subcommands: weights, device, repo paths.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "cli.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/device.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/model.hpp"

namespace offnet::cli {

// --weights W (torch .pth or .safetensors), or a seeded random checkpoint of --variant (default
// b2, seed --seed) when `allow_random` and no --weights is given.
// With random weights, a note on stderr says that their masks mean nothing.
// `check`, when given, runs on the model the weights are (read off the entries' shapes, or
// --variant's row) before any entry's data is read or made: e.g. check_size_flag.
StateDict load_weights(const Args& args, bool allow_random, const std::function<void(const ModelInfo&)>& check = {});
// --size WxH against `info`'s own size rule (ModelInfo::check_size), as a UsageError naming --size.
void check_size_flag(const ModelInfo& info, int width, int height);
// A checkpoint, with `check` run on the model its entries' shapes are before their data is read.
StateDict load_checked_checkpoint(const std::string& path, const std::function<void(const ModelInfo&)>& check);
// What identifies the weights in a report: the SHA-256 of --weights, or "random ARCH seed S".
std::string weights_identity(const Args& args);
// Every known architecture's registry row (architecture_info), made once a process.
const std::vector<ModelInfo>& every_architecture();
// A model's short name (ModelInfo::short_name: "b2", "fusenet") or architecture id ("offnet-b2")
// -> its architecture id; a UsageError naming `flag`, the choices and the nearest one otherwise.
std::string architecture_name(const std::string& name, const std::string& flag);
// "b1|b2|b3|b4|b5|sne-roadseg|roadseg-depth|fusenet": the value placeholder of --variant and
// random-weights' --model, from the registry's short names (help and completion list the values).
const char* architecture_placeholder();
// Every registry model's short name, joined by `separator` ("b1, b2, ..., fusenet" for help texts).
std::string short_names(const std::string& separator);
// "b1, b2, b3, b4, b5, sne-roadseg": the short names of the models whose second input is
// `input`, from the registry (the --sn and --depth help).
const char* models_taking(SecondInput input);
// The network sizes the registry's models take, for help texts: "multiples of 32 (16 for
// fusenet)" (each model's own rule is checked on its entries: check_size_flag).
const std::string& network_size_rule();
DeviceOptions device_options(const Args& args);  // --device N|name (not "cpu")
bool wants_cpu(const Args& args);                // --device cpu or --cpu
void describe_device(const DeviceInfo& d);       // --verbose: the device and its limits, on stderr
// Folder with the repo's scripts/ and data/: OFFNET_HOME, else <prefix>/share/offnet beside an
// installed binary (<prefix>/bin), else the source tree it was built from.
std::string repo_dir();
// Runs the sensor pipeline on the CPU reference (--device cpu, or the older --cpu switch) or on
// the selected device; `where` names which.
FrameResults run_frame_pipeline(const Args& args, const FrameConfig& config, const FrameInputs& inputs,
                                std::string& where);
// Common flag specs.
FlagSpec device_flag();         // a Vulkan device or cpu
FlagSpec vulkan_device_flag();  // a Vulkan device only (demo, validate: they compare it with the CPU)
FlagSpec json_flag();

}  // namespace offnet::cli
