// The registry of network architectures: how each is recognised from a checkpoint's entries and
// built on the CPU reference or a device. Adding a network: its folder under model/ and one row
// of kArchitectures.
#include <algorithm>

#include "model/fusenet/fusenet_arch.hpp"
#include "model/fusenet/fusenet_models.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "model/sne_roadseg/roadseg_models.hpp"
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

ModelInfo roadseg_identify(const StateDict& st) {
    roadseg::validate_state_dict(st, roadseg::has_depth_input(st));
    return roadseg::model_info(st);
}

ModelInfo fusenet_identify(const StateDict& st) {
    fusenet::validate_state_dict(st);
    return fusenet::model_info(st);
}

const Architecture kArchitectures[] = {
    {"OFF-Net (MiT-b1..b5, and the paper's ablation variants)", offnet_matches, offnet_identify, offnet_cpu,
     offnet_device},
    {"SNE-RoadSeg / RoadSeg (ResNet-152, normals or depth)", roadseg::looks_like_roadseg, roadseg_identify,
     roadseg::make_cpu_model, roadseg::make_device_model},
    {"FuseNet (two VGG16-BN encoders, rgb + depth)", fusenet::looks_like_fusenet, fusenet_identify,
     fusenet::make_cpu_model, fusenet::make_device_model},
};

// Every variant's entry list, to name the closest one when a checkpoint matches none: a file one
// entry short (the very entry an architecture is recognised by) then says which entry it lacks.
std::vector<std::pair<std::string, EntryList>> every_variant_entries() {
    std::vector<std::pair<std::string, EntryList>> out;
    std::vector<std::string> offnets = {"b1", "b2", "b3", "b4", "b5"};
    for (const std::string& v : ablation_variants()) offnets.push_back(v);
    for (const std::string& v : offnets) {
        const NetConfig c = net_config_for_variant(v);
        out.emplace_back(offnet_model_info(c, nullptr).name, expected_entries(c));
    }
    out.emplace_back("SNE-RoadSeg", roadseg::expected_entries(false));
    out.emplace_back("RoadSeg (depth input)", roadseg::expected_entries(true));
    out.emplace_back("FuseNet", fusenet::expected_entries(2));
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
    if (width < min_size || height < min_size)
        throw InvalidArgument("network size " + std::to_string(width) + "x" + std::to_string(height) + ": " + name +
                              " needs at least " + std::to_string(min_size) + "x" + std::to_string(min_size) +
                              " (it downsamples by 32)");
    require(width >= size_multiple && height >= size_multiple && width % size_multiple == 0 &&
                height % size_multiple == 0,
            "network size " + std::to_string(width) + "x" + std::to_string(height) + " is not a multiple of " +
                std::to_string(size_multiple) + " in both dimensions (" + name + " downsamples by " +
                std::to_string(size_multiple) + "; e.g. 1280x704)");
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
    std::vector<std::string> out = {"offnet-b1", "offnet-b2", "offnet-b3", "offnet-b4", "offnet-b5"};
    for (const std::string& v : ablation_variants()) out.push_back("offnet-" + v);
    for (const char* other : {"sne-roadseg", "roadseg-depth", "fusenet"}) out.push_back(other);
    return out;
}

ModelInfo architecture_info(const std::string& architecture) {
    const EntryList entries = architecture.rfind("offnet-", 0) == 0
                                  ? expected_entries(net_config_for_variant(architecture.substr(7)))
                              : architecture == "fusenet" ? fusenet::expected_entries(2)
                              : architecture == "sne-roadseg" || architecture == "roadseg-depth"
                                  ? roadseg::expected_entries(architecture == "roadseg-depth")
                                  : EntryList{};
    if (entries.empty()) throw unknown_architecture(architecture);
    // Shapes without data: identify() reads names and shapes only.
    StateDict shapes;
    for (const auto& [name, shape] : entries) {
        if (is_int64_entry(name)) {
            shapes.int64s[name] = {};
            shapes.int64_shapes[name] = shape;
        } else {
            shapes.tensors[name].shape = shape;
        }
    }
    return identify_model(shapes);
}

StateDict random_model_state(const std::string& architecture, uint32_t seed) {
    if (architecture.rfind("offnet-", 0) == 0)
        return random_state_dict(net_config_for_variant(architecture.substr(7)), seed);
    if (architecture == "sne-roadseg" || architecture == "roadseg-depth")
        return roadseg::random_state(architecture == "roadseg-depth", seed);
    if (architecture == "fusenet") return fusenet::random_state(2, seed);
    throw unknown_architecture(architecture);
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
