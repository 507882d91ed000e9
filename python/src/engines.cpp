// The device argument and the engines behind it: one Engine per selector, opened on first use and
// shared by every model, runner and sensor call that names it (opening a device and compiling its
// pipelines is slow: seconds on lavapipe). release_engines() lets them go (the package calls it
// at exit, so no device is destroyed during the interpreter's teardown).
#include <map>

#include "binding.hpp"

namespace offnet::python {

std::optional<std::string> device_selector(py::handle device) {
    if (device.is_none()) return std::string();  // the tool's default device
    // bool is an int in Python: device=True is a mistake, not device 1.
    if (py::isinstance<py::bool_>(device))
        throw InvalidArgument("device: expected None, 'default', 'cpu', an index or a name");
    if (py::isinstance<py::int_>(device)) {
        const long index = device.cast<long>();
        if (index < 0) throw InvalidArgument("device: index " + std::to_string(index) + " is negative");
        return std::to_string(index);
    }
    if (!py::isinstance<py::str>(device))
        throw InvalidArgument("device: expected None, 'cpu', 'default', an index or a name substring, got " +
                              type_name(device));
    const std::string s = device.cast<std::string>();
    if (s == "cpu") return std::nullopt;
    if (s == "default") return std::string();
    if (s.empty()) throw InvalidArgument("device: empty name (use 'default' for the library's choice)");
    return s;
}

namespace {
std::mutex engines_mutex;
std::map<std::string, std::shared_ptr<SharedEngine>> engines;  // selector -> engine
}  // namespace

std::shared_ptr<SharedEngine> engine_for(const std::string& selector) {
    std::lock_guard<std::mutex> lock(engines_mutex);
    std::shared_ptr<SharedEngine>& e = engines[selector];
    if (!e) {
        DeviceOptions options;
        options.selector = selector;  // validation layers: OFFNET_VALIDATE=1, as for the CLI
        try {
            e = std::make_shared<SharedEngine>(options);
        } catch (...) {
            engines.erase(selector);
            throw;
        }
    }
    return e;
}

void release_engines() {
    std::map<std::string, std::shared_ptr<SharedEngine>> dropped;
    {
        std::lock_guard<std::mutex> lock(engines_mutex);
        dropped.swap(engines);
    }
    // Destroyed here, outside the lock: an engine still held by a model or runner lives on with it.
}

}  // namespace offnet::python
