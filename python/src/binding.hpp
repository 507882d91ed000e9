// Shared pieces of the Python binding (the extension module offnet._offnet): numpy checks and
// hand-over, the device argument and the engine cache, calibration arguments. The binding uses
// only the public API of liboffnet.so (include/offnet).
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl/filesystem.h>

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/model.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/sensor_ref.hpp"
#include "offnet/tensor.hpp"

namespace offnet::python {
namespace py = pybind11;
using Path = std::filesystem::path;  // str or os.PathLike from Python

// ---------------------------------------------------------------- calls into the engine

// A call into the engine from Python: the GIL released, and SIGINT/SIGTERM handled as in the CLI
// while it runs (offnet::InterruptScope). A first Ctrl-C stops it where the engine polls (between
// frames, before a write) or, where it does not, is raised again for Python at the end: either way
// KeyboardInterrupt. A second one, or the first after OFFNET_STOP_GRACE_S (default 20 s), ends
// the process with 130 (143 for SIGTERM) even inside a frame or a blocking read. Members in this
// order: the scope opens with the GIL held, and closes (re-raising) after it is taken back.
class EngineCall {
public:
    EngineCall() : scope_(stop_grace_from_environment()) {}

private:
    InterruptScope scope_;
    py::gil_scoped_release unlocked_;
};

// ---------------------------------------------------------------- numpy arrays

// `obj` as a C-contiguous numpy array of `dtype` (np.float32, np.uint8, ...) and one of `ranks`;
// anything else is InvalidArgument naming `name` (no silent conversion or copy).
py::array checked_array(py::handle obj, const std::string& name, const py::dtype& dtype, const std::vector<int>& ranks);
// "float", "list", ... (for messages).
inline std::string type_name(py::handle obj) { return py::type::of(obj).attr("__name__").cast<std::string>(); }
// `obj` as a T, or InvalidArgument "<name>: expected <expected>, got <type>" (pybind11's own
// cast error names neither the argument nor the types). A bool is never taken for a number, nor
// a number for a bool.
template <class T>
T cast_arg(py::handle obj, const std::string& name, const std::string& expected) {
    const bool is_bool = py::isinstance<py::bool_>(obj);
    const bool wrong_kind = std::is_same_v<T, bool> ? !is_bool : (std::is_arithmetic_v<T> && is_bool);
    if (!wrong_kind) {
        try {
            return obj.cast<T>();
        } catch (const py::cast_error&) {
        }
    }
    // An int too large for the C++ type: say so, not "expected an int, got int".
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>)
        if (!is_bool && py::isinstance<py::int_>(obj))
            throw InvalidArgument(name + ": " + py::str(obj).cast<std::string>() + " is out of range (expected " +
                                  expected + ")");
    throw InvalidArgument(name + ": expected " + expected + ", got " + type_name(obj));
}
// A (width, height) argument: a tuple or list of two ints, each in int's range.
std::pair<int, int> size_arg(py::handle obj, const std::string& name);
// A path argument: str or os.PathLike.
inline Path path_arg(py::handle obj, const std::string& name) {
    return cast_arg<Path>(obj, name, "a path (str or os.PathLike)");
}
// A float32 array copied into a Tensor of `shape` (the one host copy: Tensor owns its storage).
Tensor to_tensor(const py::array& a, std::vector<int64_t> shape);
// InvalidArgument naming `name` at the first NaN / inf (the message of offnet::require_finite).
void require_finite_arg(const Tensor& t, const std::string& name);

// A vector moved into a numpy array without a copy (the array owns it through a capsule).
template <class T>
py::array_t<T> hand_over(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
    auto* owned = new std::vector<T>(std::move(data));
    py::capsule free_it(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    return py::array_t<T>(std::move(shape), owned->data(), free_it);
}
py::array_t<float> hand_over(Tensor&& t);  // with the tensor's shape

// ---------------------------------------------------------------- devices

// A Vulkan engine shared by every model and runner that names the same device; `mutex`
// serialises the device work done through the binding.
struct SharedEngine {
    explicit SharedEngine(const DeviceOptions& options) : engine(options) {}
    Engine engine;
    std::mutex mutex;
};

// The device argument: None or "default" = the library's choice, the tool's default without
// --device (first discrete GPU, else integrated, else lavapipe); "cpu" = the CPU reference
// (nullopt); an int index or a name substring as `offnet --device` takes it. Called with the GIL
// held.
std::optional<std::string> device_selector(py::handle device);
// The engine for a selector, opened on first use and kept (call without the GIL: opening a device
// is slow). release_engines() drops the cache's references: a device closes once nothing else
// (a Model's device copy, a Freespace) holds it.
std::shared_ptr<SharedEngine> engine_for(const std::string& selector);
void release_engines();

// ---------------------------------------------------------------- calibration

// A calibration file as read_calib returns it: ORFD (calib/<ts>.txt) or KITTI (P2, R0_rect,
// Tr_velo_to_cam).
struct Calib {
    bool kitti = false;
    std::string path;
    OrfdCalib orfd;
    KittiCalib kitti_calib;
    CameraIntrinsics intrinsics() const { return kitti ? kitti_calib.intrinsics() : orfd.intrinsics(); }
    ProjectionParams projection(int width, int height) const {
        return kitti ? kitti_projection(kitti_calib, width, height) : orfd_projection(orfd, width, height);
    }
};
// "orfd" -> false, "kitti" -> true; anything else (another string, or not a string)
// InvalidArgument naming `name`.
bool parse_format(py::handle format, const std::string& name = "format");
Calib read_calib(const std::string& path, bool kitti);
// `calib`: a Calib, or a path read in `format` (None = "orfd"). A Calib of another format than
// the one asked for is InvalidArgument.
Calib calib_arg(py::handle calib, py::handle format);

// An H x W uint8 picture (channels 1) or H x W x 3 uint8 RGB (channels 3), non-empty, copied.
ImageU8 image_u8_arg(py::handle image, const std::string& name, int channels);
// HxW depth in metres from a float32 array (as is) or a uint16 array of depth PNG values
// (value / png_scale, as read_depth_png divides); finite and >= 0, else InvalidArgument naming `name`.
Tensor depth_arg(py::handle depth, const std::string& name, float png_scale);
// LiDAR points: N x C float32 (C in [3, kMaxPointFields]: x, y, z, then anything) -> PointCloud
// (points with a NaN/inf coordinate dropped, as read_lidar_bin drops them). 16 fields hold every
// scanner's record (x, y, z, intensity, ring, time, ...); a wider float32 array is a depth map.
constexpr int kMaxPointFields = 16;
PointCloud points_arg(py::handle points, const std::string& name);

// The checkpoint of an offnet.Model (models.cpp), or nullptr when `obj` is not one.
const StateDict* model_state(py::handle obj);

// ---------------------------------------------------------------- the module's parts

void def_errors(py::module_& m);
void def_models(py::module_& m);
void def_sensors(py::module_& m);
void def_freespace(py::module_& m);

}  // namespace offnet::python
