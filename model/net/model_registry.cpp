// The registry of network architectures: how each is recognised from a checkpoint's entries,
// named (its architecture ids, their entry lists and random weights), built on the CPU reference
// or a device, and validated (its layer rows and logits bar). Adding a network: its folder under
// model/ and one row of kArchitectures.
#include "model/net/model_registry.hpp"

#include <algorithm>

#include "core/tolerances.hpp"
#include "model/fusenet/fusenet_arch.hpp"
#include "model/fusenet/fusenet_models.hpp"
#include "model/fusenet/fusenet_nodes.hpp"
#include "model/graph/node_checks.hpp"
#include "model/offnet/offnet_layer_rows.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"
#include "model/sne_roadseg/roadseg_nodes.hpp"
#include "offnet/error.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"
#include "offnet/network.hpp"

namespace offnet {
namespace {

struct Architecture {
    const char* family;                       // for error messages
    bool (*matches)(const StateDict&);        // recognised by its entries
    ModelInfo (*identify)(const StateDict&);  // validates exactly, names the variant
    std::unique_ptr<Model> (*cpu)(const StateDict&);
    std::unique_ptr<DeviceModel> (*device)(Engine&, const StateDict&, int, int, const GpuNetworkOptions&);
    std::vector<std::string> (*ids)();            // its architecture ids (random weights, info)
    const char* id_prefix;                        // also ids of this row: any with this prefix
    EntryList (*entries)(const std::string& id);  // the entry list of one id
    StateDict (*random)(const std::string& id, uint32_t seed);
    std::vector<ValidationRow> (*layers)(Engine&, const StateDict&, int, int, const ValidationOptions&);
    const check::Tolerance* logits_bar;       // device logits vs the literal CPU reference, fp32
    const check::Tolerance* fp16_logits_bar;  // the same with fp16 storage (where it has it)
};

bool offnet_matches(const StateDict& st) { return st.tensors.count("patch_embed1.proj.weight") > 0; }
ModelInfo offnet_identify(const StateDict& st) {
    const NetConfig cfg = derive_net_config(st);
    validate_state_dict(st, cfg);
    return offnet_model_info(cfg, &st);
}
std::unique_ptr<Model> offnet_cpu(const StateDict& st) { return std::make_unique<CpuNetwork>(st); }
std::unique_ptr<DeviceModel> offnet_device(Engine& e, const StateDict& st, int w, int h, const GpuNetworkOptions& o) {
    return std::make_unique<GpuNetwork>(e, st, w, h, o);
}
// OFF-Net's ids are its row's prefix and a variant: offnet-b2, offnet-b2-s3, offnet-mit_b2.
constexpr const char* kOffnetIdPrefix = "offnet-";
std::vector<std::string> offnet_ids() {
    std::vector<std::string> out;
    for (const char* v : {"b1", "b2", "b3", "b4", "b5"}) out.push_back(kOffnetIdPrefix + std::string(v));
    for (const std::string& v : ablation_variants()) out.push_back(kOffnetIdPrefix + v);
    return out;
}
NetConfig offnet_config(const std::string& id) {
    return net_config_for_variant(id.substr(std::char_traits<char>::length(kOffnetIdPrefix)));
}
EntryList offnet_entries(const std::string& id) { return expected_entries(offnet_config(id)); }
StateDict offnet_random(const std::string& id, uint32_t seed) { return random_state_dict(offnet_config(id), seed); }

ModelInfo roadseg_identify(const StateDict& st) {
    roadseg::validate_state_dict(st, roadseg::has_depth_input(st));
    return roadseg::model_info(st);
}
std::vector<std::string> roadseg_ids() { return {"sne-roadseg", "roadseg-depth"}; }
EntryList roadseg_entries(const std::string& id) { return roadseg::expected_entries(id == "roadseg-depth"); }
StateDict roadseg_random(const std::string& id, uint32_t seed) {
    return roadseg::random_state(id == "roadseg-depth", seed);
}
// One row per conv node. Under fp16 storage none: the device folds BatchNorm into the weights
// before rounding them to binary16, the reference would round the unfolded ones, so a single layer
// has no reference of the same inputs; the whole network's fp16 row (its parity bar) covers them.
std::vector<ValidationRow> roadseg_layers(Engine& e, const StateDict& st, int w, int h, const ValidationOptions& o) {
    if (o.fp16_storage) return {};
    const graph::NodeList nodes = roadseg::node_list(w, h, roadseg::has_depth_input(st) ? 1 : 3, gpu::Storage::F32);
    return graph::check_nodes(e, nodes, st, o.timing_repeats);
}

ModelInfo fusenet_identify(const StateDict& st) {
    fusenet::validate_state_dict(st);
    return fusenet::model_info(st);
}
std::vector<std::string> fusenet_ids() { return {"fusenet"}; }
EntryList fusenet_entries(const std::string&) { return fusenet::expected_entries(2); }
StateDict fusenet_random(const std::string&, uint32_t seed) { return fusenet::random_state(2, seed); }
// One row per conv node, float32 only (validate_network refuses fp16 storage for FuseNet).
std::vector<ValidationRow> fusenet_layers(Engine& e, const StateDict& st, int w, int h, const ValidationOptions& o) {
    return graph::check_nodes(e, fusenet::node_list(fusenet::labels_of(st), w, h), st, o.timing_repeats);
}

// Logits bars: OFF-Net 1e-3 abs-or-rel, NMSE 1e-8 after ~20 layers; SNE-RoadSeg 1e-3 abs;
// FuseNet its full-size NMSE bar at every size (near-tie unpooling: validate's seeded random
// FuseNet at 64x64 gave max abs 1.3e-2, NMSE 8.4e-5 device vs CPU, 2026-12-24, where the calibrated
// parity goldens hold 1e-3); fp16 storage: the fp16 parity bars (the tests' bars). FuseNet has no
// fp16 form (validate_network refuses it first).
const Architecture kArchitectures[] = {
    {"OFF-Net (MiT-b1..b5, and the paper's ablation variants)", offnet_matches, offnet_identify, offnet_cpu,
     offnet_device, offnet_ids, kOffnetIdPrefix, offnet_entries, offnet_random, offnet_validate_layers,
     &tolerances::kLogits, &tolerances::kFp16Network},
    {"SNE-RoadSeg / RoadSeg (ResNet-152, normals or depth)", roadseg::looks_like_roadseg, roadseg_identify,
     roadseg::make_cpu_model, roadseg::make_device_model, roadseg_ids, nullptr, roadseg_entries, roadseg_random,
     roadseg_layers, &tolerances::kCnnLogits, &tolerances::kFp16CnnLogits},
    {"FuseNet (two VGG16-BN encoders, rgb + depth)", fusenet::looks_like_fusenet, fusenet_identify,
     fusenet::make_cpu_model, fusenet::make_device_model, fusenet_ids, nullptr, fusenet_entries, fusenet_random,
     fusenet_layers, &tolerances::kFuseNetLogits, nullptr},
};

// The row whose id `architecture` is (a listed id, or one with the row's prefix: "offnet-" then
// any variant net_config_for_variant reads, e.g. offnet-mit_b2), or nullptr.
const Architecture* architecture_named(const std::string& architecture) {
    for (const Architecture& a : kArchitectures) {
        if (a.id_prefix && architecture.rfind(a.id_prefix, 0) == 0) return &a;
        for (const std::string& id : a.ids())
            if (id == architecture) return &a;
    }
    return nullptr;
}

// A checkpoint of `entries`' names and shapes, without data (identify() reads nothing else).
StateDict shapes_of(const EntryList& entries) {
    StateDict shapes;
    for (const auto& [name, shape] : entries) {
        if (is_int64_entry(name)) {
            shapes.int64s[name] = {};
            shapes.int64_shapes[name] = shape;
        } else {
            shapes.tensors[name].shape = shape;
        }
    }
    return shapes;
}

// Every variant's entry list, to name the closest one when a checkpoint matches none: a file one
// entry short (the very entry an architecture is recognised by) then says which entry it lacks.
std::vector<std::pair<std::string, EntryList>> every_variant_entries() {
    std::vector<std::pair<std::string, EntryList>> out;
    for (const Architecture& a : kArchitectures)
        for (const std::string& id : a.ids()) {
            EntryList entries = a.entries(id);
            out.emplace_back(a.identify(shapes_of(entries)).name, std::move(entries));
        }
    return out;
}

// "; closest: NAME (has N of its M entries; missing: a, b, ...)", or "" when no variant has even
// half of its entries in the checkpoint (then it is some other network, not a damaged one).
std::string closest_architecture(const StateDict& st) {
    std::string best_name;
    std::vector<std::string> best_missing;
    size_t best_present = 0, best_total = 1;
    for (const auto& [name, entries] : every_variant_entries()) {
        std::vector<std::string> missing;
        for (const auto& e : entries)
            if (!st.contains(e.first)) missing.push_back(e.first);
        const size_t present = entries.size() - missing.size();
        if (present * best_total > best_present * entries.size()) {
            best_name = name;
            best_missing = missing;
            best_present = present;
            best_total = entries.size();
        }
    }
    if (best_name.empty() || 2 * best_present < best_total) return "";
    std::string list;
    for (size_t i = 0; i < best_missing.size() && i < 5; ++i) list += (i ? ", " : "") + best_missing[i];
    if (best_missing.size() > 5) list += ", ... (" + std::to_string(best_missing.size() - 5) + " more)";
    return "; closest: " + best_name + " (has " + std::to_string(best_present) + " of its " +
           std::to_string(best_total) + " entries; missing: " + list + ")";
}

const Architecture& architecture_of(const StateDict& st) {
    for (const Architecture& a : kArchitectures)
        if (a.matches(st)) return a;
    std::string found;
    int shown = 0;
    for (const auto& kv : st.tensors) {
        if (shown++ == 4) break;
        found += (found.empty() ? "" : ", ") + kv.first + " " + kv.second.shape_str();
    }
    std::string known;
    for (const Architecture& a : kArchitectures) known += (known.empty() ? "" : "; ") + std::string(a.family);
    throw Error("checkpoint matches no known architecture (" + std::to_string(st.size()) + " entries" +
                (found.empty() ? "" : ", e.g. " + found) + "); known: " + known + closest_architecture(st));
}

Error unknown_architecture(const std::string& architecture) {
    std::string known;
    for (const std::string& k : known_architectures()) known += (known.empty() ? "" : ", ") + k;
    return Error("unknown architecture '" + architecture + "' (known: " + known + ")");
}

}  // namespace

void ModelInfo::check_size(int width, int height) const {
    // One rule in both messages: the multiple and the least size (FuseNet: 16, and 32 for its
    // five poolings; the others 32 and 32).
    const std::string wxh = std::to_string(width) + "x" + std::to_string(height);
    const std::string least = std::to_string(min_size) + "x" + std::to_string(min_size);
    const std::string multiple = std::to_string(size_multiple);
    if (width < min_size || height < min_size)
        throw InvalidArgument("network size " + wxh + ": " + name + " needs at least " + least + " (in multiples of " +
                              multiple + "; e.g. 1280x704)");
    // An Error, not an InvalidArgument, as before: a tensor of another size given to a model is not
    // a usage error of the tool (offnet net's exit 1).
    if (width % size_multiple != 0 || height % size_multiple != 0)
        throw Error("network size " + wxh + " is not a multiple of " + multiple + " in both dimensions (" + name +
                    " takes multiples of " + multiple + ", at least " + least + "; e.g. 1280x704)");
}

void ModelInfo::check_inputs(const Tensor& rgb, const Tensor& second) const {
    require(rgb.rank() == 4 && rgb.shape[0] == 1 && rgb.shape[1] == 3,
            name + ": input 'rgb' must be 1x3xHxW float32, got " + rgb.shape_str());
    require(second.rank() == 4 && second.shape[0] == 1 && second.shape[1] == second_channels,
            name + ": input '" + second_input_name() + "' (" + second_input_flag() + ") must be 1x" +
                std::to_string(second_channels) + "xHxW float32, got " + second.shape_str());
    require(rgb.shape[2] == second.shape[2] && rgb.shape[3] == second.shape[3],
            name + ": inputs rgb " + rgb.shape_str() + " and " + second_input_name() + " " + second.shape_str() +
                " differ in size");
    check_size(static_cast<int>(rgb.shape[3]), static_cast<int>(rgb.shape[2]));
    require_finite(rgb, name + ": input 'rgb'");
    require_finite(second, name + ": input '" + second_input_name() + "'");
}

ModelInfo identify_model(const StateDict& state) { return architecture_of(state).identify(state); }

std::vector<std::string> known_architectures() {
    std::vector<std::string> out;
    for (const Architecture& a : kArchitectures)
        for (const std::string& id : a.ids()) out.push_back(id);
    return out;
}

ModelInfo architecture_info(const std::string& architecture) {
    const Architecture* a = architecture_named(architecture);
    if (!a) throw unknown_architecture(architecture);
    return a->identify(shapes_of(a->entries(architecture)));
}

StateDict random_model_state(const std::string& architecture, uint32_t seed) {
    const Architecture* a = architecture_named(architecture);
    if (!a) throw unknown_architecture(architecture);
    return a->random(architecture, seed);
}

std::vector<ValidationRow> validate_layers(Engine& engine, const StateDict& state, int width, int height,
                                           const ValidationOptions& options) {
    return architecture_of(state).layers(engine, state, width, height, options);
}

const check::Tolerance& network_logits_bar(const StateDict& state, bool fp16_storage) {
    const Architecture& a = architecture_of(state);
    const check::Tolerance* bar = fp16_storage ? a.fp16_logits_bar : a.logits_bar;
    require(bar != nullptr, std::string("validate: ") + a.family + " has no fp16 storage");
    return *bar;
}

std::unique_ptr<Model> load_cpu_model(const StateDict& state) { return architecture_of(state).cpu(state); }

std::unique_ptr<DeviceModel> load_device_model(Engine& engine, const StateDict& state, int width, int height,
                                               const GpuNetworkOptions& options) {
    // Every buffer is allocated and every dispatch recorded here: a size the device cannot hold
    // (memory, or a binding past maxStorageBufferRange) fails now, before any frame, named.
    auto too_big = [&](const Error& e) {
        return identify_model(state).name + " at " + std::to_string(width) + "x" + std::to_string(height) +
               " does not fit on " + engine.device().name + ": " + e.what() + " (a smaller --size?)";
    };
    try {
        return architecture_of(state).device(engine, state, width, height, options);
    } catch (const OutOfDeviceMemory& e) {
        throw OutOfDeviceMemory(too_big(e));
    } catch (const DeviceLost&) {
        throw;
    } catch (const Error& e) {
        if (std::string(e.what()).find("maxStorageBufferRange") != std::string::npos) throw InvalidArgument(too_big(e));
        throw;
    }
}

}  // namespace offnet
