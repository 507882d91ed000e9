// offnet._offnet: the extension module behind the Python package `offnet` (python/offnet/).
// Errors, devices and the registration of the other parts (models.cpp, sensors.cpp,
// freespace.cpp).
#include <pybind11/stl.h>

#include "binding.hpp"
#include "offnet/device.hpp"
#include "offnet/lavapipe_shader_cache.hpp"

namespace offnet::python {
namespace {

// The Python classes of the library's errors (created once, owned by the module).
PyObject *error, *invalid_argument, *device_not_found, *out_of_device_memory, *device_lost, *write_error;

PyObject* new_error(py::module_& m, const char* name, std::vector<PyObject*> bases, const char* doc) {
    py::tuple b(bases.size());
    for (size_t i = 0; i < bases.size(); ++i) b[i] = py::reinterpret_borrow<py::object>(bases[i]);
    PyObject* cls = PyErr_NewExceptionWithDoc((std::string("offnet.") + name).c_str(), doc, b.ptr(), nullptr);
    if (!cls) throw py::error_already_set();
    m.attr(name) = py::reinterpret_borrow<py::object>(cls);
    return cls;
}

}  // namespace

void def_errors(py::module_& m) {
    error = new_error(m, "Error", {PyExc_RuntimeError},
                      "Every failure of the library (offnet::Error): the message "
                      "names the thing and what was expected.");
    // A value the caller chose that the library cannot take; also a ValueError.
    invalid_argument = new_error(m, "InvalidArgument", {error, PyExc_ValueError},
                                 "A bad argument: wrong dtype, shape, size, format or value (also a ValueError).");
    device_not_found = new_error(m, "DeviceNotFound", {invalid_argument},
                                 "The device index or name matches no Vulkan device (offnet.devices()).");
    out_of_device_memory = new_error(m, "OutOfDeviceMemory", {error},
                                     "A device allocation failed; nothing of the call stays allocated and the "
                                     "device stays usable (a smaller size may fit).");
    device_lost = new_error(m, "DeviceLost", {error},
                            "The Vulkan device was lost: objects made on it fail from now on; make new ones.");
    write_error = new_error(m, "WriteError", {error}, "An output file could not be written.");
    py::register_exception_translator(
        [](std::exception_ptr p) {  // NOLINT(performance-unnecessary-value-param): pybind11 takes it by value
            try {
                if (p) std::rethrow_exception(p);
            } catch (const DeviceNotFound& e) {
                PyErr_SetString(device_not_found, e.what());
            } catch (const InvalidArgument& e) {
                PyErr_SetString(invalid_argument, e.what());
            } catch (const OutOfDeviceMemory& e) {
                PyErr_SetString(out_of_device_memory, e.what());
            } catch (const DeviceLost& e) {
                PyErr_SetString(device_lost, e.what());
            } catch (const WriteError& e) {
                PyErr_SetString(write_error, e.what());
            } catch (const Interrupted& e) {
                PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
            } catch (const Error& e) {
                PyErr_SetString(error, e.what());
            }
        });
}

}  // namespace offnet::python

PYBIND11_MODULE(_offnet, m) {
    using namespace offnet::python;
    m.doc() = "offnet-vk: off-road freespace detection (OFF-Net, SNE-RoadSeg, FuseNet, a geometric baseline) on "
              "Vulkan or the CPU reference. See the package offnet.";
    // At import, before any Vulkan call: one Mesa shader cache per LP_NATIVE_VECTOR_WIDTH.
    offnet::separate_lavapipe_shader_cache_by_width();
    m.attr("__version__") = OFFNET_VERSION;
    def_errors(m);
    m.def(
        "devices",
        [] {
            std::vector<offnet::DeviceInfo> found;
            {
                EngineCall unlocked;  // creates a Vulkan instance
                found = offnet::list_devices();
            }
            py::list out;
            for (const auto& d : found)
                out.append(
                    py::dict(py::arg("index") = d.index, py::arg("name") = d.name, py::arg("type") = d.type,
                             py::arg("driver") = d.driver, py::arg("driver_name") = d.driver_name,
                             py::arg("driver_info") = d.driver_info, py::arg("driver_version") = d.driver_version,
                             py::arg("api_version") = d.api_version, py::arg("vendor_id") = d.vendor_id,
                             py::arg("device_id") = d.device_id, py::arg("subgroup_size") = d.subgroup_size,
                             py::arg("max_shared_memory_bytes") = d.max_shared_memory_bytes,
                             py::arg("max_storage_buffer_range") = d.max_storage_buffer_range,
                             py::arg("max_workgroup_invocations") = d.max_workgroup_invocations,
                             py::arg("max_texel_buffer_elements") = d.max_texel_buffer_elements,
                             py::arg("timestamps") = d.timestamps, py::arg("fp16_arithmetic") = d.fp16_arithmetic,
                             py::arg("fp16_storage") = d.fp16_storage, py::arg("int64") = d.int64));
            return out;
        },
        "Every Vulkan device, as `offnet devices` lists them: a list of dicts (index, name, type, driver, "
        "driver_name, driver_info, driver_version, api_version, vendor_id, device_id, subgroup_size, limits, "
        "timestamps, fp16 support, int64). `device=` takes the index or a name substring.");
    m.def(
        "release_devices",
        [] {
            EngineCall unlocked;
            release_engines();
        },
        "Closes the Vulkan devices opened so far, except those a live Model or Freespace still uses (also "
        "called at exit).");
    m.def("_take_teardown_validation_messages", &offnet::take_teardown_validation_messages,
          "Validation messages reported while a device was closed (leaked objects); clears them (for tests).");
    def_models(m);
    def_sensors(m);
    def_freespace(m);
}
