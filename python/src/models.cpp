// Checkpoints and networks: offnet.load / offnet.random_model give a Model (its ModelInfo; forward
// on the CPU reference or a Vulkan device, the device model cached per device and size; save as
// safetensors).
#include <pybind11/stl.h>

#include <algorithm>
#include <map>
#include <tuple>

#include "binding.hpp"
#include "offnet/checkpoint.hpp"

namespace offnet::python {
namespace {

struct PyModel {
    StateDict state;
    ModelInfo info;
    std::mutex mutex;  // guards the two caches (and so serialises forward calls on one model)
    std::unique_ptr<Model> cpu;
    struct OnDevice {
        std::shared_ptr<SharedEngine> engine;  // declared first: the network is released before it
        std::unique_ptr<DeviceModel> net;
        OnDevice() = default;
        OnDevice(const OnDevice&) = delete;
        OnDevice& operator=(const OnDevice&) = delete;
        // Freed (GIL held) once no other thread works on the device: a thread holding the device's
        // mutex never waits for the GIL, so this waits at most for that work, never deadlocks.
        ~OnDevice() {
            if (!net) return;
            std::lock_guard<std::mutex> lock(engine->mutex);
            net.reset();
        }
    };
    std::map<std::tuple<std::string, int, int, bool>, OnDevice> on_device;  // (selector, w, h, fp16)
};

std::shared_ptr<PyModel> make_model(StateDict&& state) {
    auto m = std::make_shared<PyModel>();
    m->info = identify_model(state);
    m->state = std::move(state);
    return m;
}

// 1 x C x H x W, or C x H x W (a batch of one is the only batch the networks take).
Tensor network_input(py::handle obj, const std::string& name, int64_t channels) {
    const py::array a = checked_array(obj, name, py::dtype::of<float>(), {3, 4});
    const int lead = static_cast<int>(a.ndim()) - 3;
    if ((lead == 1 && a.shape(0) != 1) || a.shape(lead) != channels)
        throw InvalidArgument(name + ": expected 1x" + std::to_string(channels) + "xHxW or " +
                              std::to_string(channels) + "xHxW float32, got " +
                              shape_to_string(std::vector<int64_t>(a.shape(), a.shape() + a.ndim())));
    return to_tensor(a, {1, channels, a.shape(lead + 1), a.shape(lead + 2)});
}

py::array_t<float> forward(PyModel& m, py::handle rgb_obj, py::handle second_obj, py::handle device, bool fp16) {
    const Tensor rgb = network_input(rgb_obj, "rgb", 3);
    const Tensor second = network_input(second_obj, m.info.second_input_name(), m.info.second_channels);
    const std::optional<std::string> selector = device_selector(device);
    if (!selector && fp16) throw InvalidArgument("fp16_storage needs a Vulkan device (not the CPU reference)");
    try {
        m.info.check_inputs(rgb, second);  // size rule, NaN/inf: the tool's messages
    } catch (const Error& e) {
        throw InvalidArgument(e.what());
    }
    Tensor logits;
    {
        EngineCall unlocked;
        std::lock_guard<std::mutex> lock(m.mutex);
        if (!selector) {
            if (!m.cpu) m.cpu = load_cpu_model(m.state);
            logits = m.cpu->forward(rgb, second);
        } else {
            const int w = static_cast<int>(rgb.dim(3)), h = static_cast<int>(rgb.dim(2));
            PyModel::OnDevice& slot = m.on_device[{*selector, w, h, fp16}];
            if (!slot.engine) slot.engine = engine_for(*selector);
            std::lock_guard<std::mutex> device_lock(slot.engine->mutex);
            if (!slot.net) {
                GpuNetworkOptions options;
                options.fp16_storage = fp16;
                slot.net = load_device_model(slot.engine->engine, m.state, w, h, options);  // records the pass once
            }
            logits = slot.net->forward(rgb, second);
        }
    }
    return hand_over(std::move(logits));
}

}  // namespace

const StateDict* model_state(py::handle obj) {
    return py::isinstance<PyModel>(obj) ? &obj.cast<const PyModel&>().state : nullptr;
}

void def_models(py::module_& m) {
    py::class_<ModelInfo>(m, "ModelInfo", "What a checkpoint is: its network, inputs, size rule and output size.")
        .def_property_readonly(
            "kind", [](const ModelInfo& i) { return i.family; },
            "'offnet', 'sne-roadseg', 'roadseg-depth' or 'fusenet'")
        .def_readonly("name", &ModelInfo::name, "e.g. 'OFF-Net (MiT-b2)'")
        .def_readonly("architecture", &ModelInfo::architecture, "short id, e.g. 'offnet-b2' (known_architectures())")
        .def_property_readonly("second_input", &ModelInfo::second_input_name, "'normals' or 'depth'")
        .def_readonly("second_channels", &ModelInfo::second_channels, "3 (normals) or 1 (depth)")
        .def_readonly("size_multiple", &ModelInfo::size_multiple, "H and W must be positive multiples of it")
        .def_readonly("output_divisor", &ModelInfo::output_divisor, "logits are H/d x W/d")
        .def_readonly("num_classes", &ModelInfo::num_classes)
        .def_readonly("parameters", &ModelInfo::parameters, "learnable parameters, as model.parameters() counts")
        .def_property_readonly(
            "paper_row",
            [](const ModelInfo& i) -> py::object {
                if (!i.paper_row) return py::none();
                const PaperRow& r = *i.paper_row;
                return py::dict(py::arg("accuracy") = r.accuracy, py::arg("precision") = r.precision,
                                py::arg("recall") = r.recall, py::arg("f_score") = r.f_score, py::arg("iou") = r.iou);
            },
            "the model's row of the ORFD paper's table (percent), or None")
        .def(
            "check_size",
            [](const ModelInfo& i, py::handle width, py::handle height) {
                try {
                    i.check_size(cast_arg<int>(width, "width", "an int"), cast_arg<int>(height, "height", "an int"));
                } catch (const Error& e) {
                    throw InvalidArgument(e.what());
                }
            },
            py::arg("width"), py::arg("height"), "InvalidArgument when width x height is not a size the model takes")
        .def("__repr__", [](const ModelInfo& i) {
            return "<offnet.ModelInfo " + i.architecture + ": " + i.name + ", rgb + " + i.second_input_name() +
                   ", sizes multiple of " + std::to_string(i.size_multiple) + ", logits H/" +
                   std::to_string(i.output_divisor) + " x W/" + std::to_string(i.output_divisor) + ">";
        });

    py::class_<PyModel, std::shared_ptr<PyModel>>(m, "Model", "A network's checkpoint, ready to run (offnet.load).")
        .def_property_readonly("info", [](const PyModel& p) { return p.info; })
        .def("forward", &forward, py::arg("rgb"), py::arg("second"), py::arg("device") = py::none(),
             py::arg("fp16_storage") = false,
             "Logits (1 x classes x H/d x W/d float32) of rgb (1x3xHxW or 3xHxW float32, RGB in [0, 1]) and the "
             "second input (1xCxHxW or CxHxW: normals or depth, as info.second_input). device: None or "
             "'default' = the default device (the tool's), 'cpu' = the CPU reference, an index or a name substring "
             "= that Vulkan device (the device model is "
             "recorded once per device and size and kept: clear_cache() frees it).")
        .def(
            "clear_cache",
            [](PyModel& p) {
                EngineCall unlocked;
                std::lock_guard<std::mutex> lock(p.mutex);
                p.on_device.clear();
                p.cpu.reset();
            },
            "Frees the device models (and their devices, if nothing else holds them) and the CPU model.")
        .def(
            "save",
            [](const PyModel& p, py::handle path_obj) {
                const Path path = path_arg(path_obj, "path");
                EngineCall unlocked;
                save_checkpoint(path.string(), p.state);
            },
            py::arg("path"),
            "Writes the checkpoint: .safetensors, or .pth/.pt/.ckpt as torch.save's zip (which the published "
            "code's torch.load reads); any other ending is an InvalidArgument. `offnet --weights` reads both.")
        .def("__repr__", [](const PyModel& p) { return "<offnet.Model " + p.info.name + ">"; });

    m.def(
        "load",
        [](py::handle path_obj) {
            const Path path = path_arg(path_obj, "path");
            StateDict state;
            {
                EngineCall unlocked;
                // The architecture is checked on the entries' shapes before their data is read.
                state = load_checkpoint(path.string(), [](const StateDict& shapes) { identify_model(shapes); });
            }
            return make_model(std::move(state));
        },
        py::arg("path"),
        "A checkpoint (torch.save zip or legacy, or safetensors) as a Model; the file says which network it is.");
    m.def(
        "random_model",
        [](const std::string& architecture, uint32_t seed) {
            const std::vector<std::string> known = known_architectures();
            if (std::find(known.begin(), known.end(), architecture) == known.end()) {
                std::string list;
                for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
                throw InvalidArgument("architecture '" + architecture + "': expected one of " + list);
            }
            StateDict state;
            {
                EngineCall unlocked;
                state = random_model_state(architecture, seed);
            }
            return make_model(std::move(state));
        },
        py::arg("architecture"), py::arg("seed") = 0,
        "A seeded random checkpoint of a known architecture (known_architectures()), as `offnet bench --variant`.");
    m.def("known_architectures", &known_architectures);
}

}  // namespace offnet::python
