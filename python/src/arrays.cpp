// numpy arrays in and out: inputs are checked (dtype, shape, C order) while the GIL is held and
// copied once into the library's Tensor / ImageU8 / PointCloud (they own their storage); outputs
// are the library's vectors handed to numpy without a copy.
#include <cstring>

#include "binding.hpp"

namespace offnet::python {

py::array checked_array(py::handle obj, const std::string& name, const py::dtype& dtype,
                        const std::vector<int>& ranks) {
    if (!py::isinstance<py::array>(obj))
        throw InvalidArgument(name + ": expected a numpy array, got " + type_name(obj));
    auto a = py::reinterpret_borrow<py::array>(obj);
    // No conversion: a float64 or a byte-swapped array would be a silent copy with another meaning.
    if (a.dtype().num() != dtype.num())
        throw InvalidArgument(name + ": expected dtype " + dtype.attr("name").cast<std::string>() + ", got " +
                              a.dtype().attr("name").cast<std::string>());
    if (a.dtype().byteorder() == '>')  // its name is the same "float32": say what differs
        throw InvalidArgument(name + ": expected native (little-endian) " + dtype.attr("name").cast<std::string>() +
                              ", got big-endian (" + a.dtype().attr("str").cast<std::string>() + "); pass " + name +
                              ".astype(" + name + ".dtype.newbyteorder('='))");
    bool rank_ok = false;
    std::string wanted;
    for (int r : ranks) {
        rank_ok = rank_ok || a.ndim() == r;
        wanted += (wanted.empty() ? "" : " or ") + std::to_string(r);
    }
    if (!rank_ok)
        throw InvalidArgument(name + ": expected " + wanted + " dimensions, got shape " +
                              shape_to_string(std::vector<int64_t>(a.shape(), a.shape() + a.ndim())));
    // A strided view would need a copy; the caller decides (np.ascontiguousarray).
    if (!(a.flags() & py::array::c_style))
        throw InvalidArgument(name +
                              ": the array is not C-contiguous (a view or a transpose); pass "
                              "np.ascontiguousarray(" +
                              name + ")");
    return a;
}

Tensor to_tensor(const py::array& a, std::vector<int64_t> shape) {
    Tensor t(std::move(shape));
    require(static_cast<py::ssize_t>(t.data.size()) == a.size(), "to_tensor: element count mismatch");
    if (!t.data.empty()) std::memcpy(t.data.data(), a.data(), t.bytes());
    return t;
}

void require_finite_arg(const Tensor& t, const std::string& name) {
    try {
        require_finite(t, name);
    } catch (const Error& e) {
        throw InvalidArgument(e.what());
    }
}

py::array_t<float> hand_over(Tensor&& t) {
    std::vector<py::ssize_t> shape(t.shape.begin(), t.shape.end());
    return hand_over(std::move(t.data), std::move(shape));
}

ImageU8 image_u8_arg(py::handle image, const std::string& name, int channels) {
    const py::array a = checked_array(image, name, py::dtype::of<uint8_t>(), {channels == 1 ? 2 : 3});
    if (channels == 3 && a.shape(2) != 3)
        throw InvalidArgument(name + ": expected H x W x 3 uint8 RGB, got " +
                              shape_to_string({a.shape(0), a.shape(1), a.shape(2)}));
    if (a.shape(0) == 0 || a.shape(1) == 0) throw InvalidArgument(name + ": the picture is empty (0 pixels)");
    ImageU8 img;
    img.height = static_cast<int>(a.shape(0));
    img.width = static_cast<int>(a.shape(1));
    img.channels = channels;
    const auto* bytes = static_cast<const uint8_t*>(a.data());
    img.data.assign(bytes, bytes + a.size());
    return img;
}

Tensor depth_arg(py::handle depth, const std::string& name, float png_scale) {
    const bool png_values = py::isinstance<py::array>(depth) &&
                            py::reinterpret_borrow<py::array>(depth).dtype().num() == py::dtype::of<uint16_t>().num();
    if (png_values) {
        const py::array a = checked_array(depth, name, py::dtype::of<uint16_t>(), {2});
        Tensor t({a.shape(0), a.shape(1)});
        const auto* v = static_cast<const uint16_t*>(a.data());
        // float32 division, as read_depth_png (and the Python loaders) do.
        for (size_t i = 0; i < t.data.size(); ++i) t.data[i] = static_cast<float>(v[i]) / png_scale;
        return t;
    }
    const py::array a = checked_array(depth, name, py::dtype::of<float>(), {2});
    Tensor t = to_tensor(a, {a.shape(0), a.shape(1)});
    require_finite_arg(t, name);
    for (size_t i = 0; i < t.data.size(); ++i)
        if (t.data[i] < 0)
            throw InvalidArgument(name + ": depth must be >= 0 metres (0 = no data); pixel (" +
                                  std::to_string(i / t.dim(1)) + ", " + std::to_string(i % t.dim(1)) + ") is " +
                                  std::to_string(t.data[i]));
    return t;
}

PointCloud points_arg(py::handle points, const std::string& name) {
    const py::array a = checked_array(points, name, py::dtype::of<float>(), {2});
    if (a.shape(1) < 3 || a.shape(1) > kMaxPointFields)
        throw InvalidArgument(name + ": expected N x C LiDAR points with C in [3, " + std::to_string(kMaxPointFields) +
                              "] (x, y, z first), got N x " + std::to_string(a.shape(1)));
    try {
        return point_cloud_from_records(static_cast<const float*>(a.data()), static_cast<size_t>(a.shape(0)),
                                        static_cast<int>(a.shape(1)), name);
    } catch (const Error& e) {
        throw InvalidArgument(e.what());  // no point, or none finite: the argument is unusable
    }
}

std::pair<int, int> size_arg(py::handle obj, const std::string& name) {
    const bool pair = (py::isinstance<py::tuple>(obj) || py::isinstance<py::list>(obj)) && py::len(obj) == 2;
    if (!pair) throw InvalidArgument(name + ": expected (width, height), two ints, got " + type_name(obj));
    const auto item = [&](size_t i) { return py::reinterpret_borrow<py::sequence>(obj)[i]; };
    return {cast_arg<int>(item(0), name + " width", "an int"), cast_arg<int>(item(1), name + " height", "an int")};
}

}  // namespace offnet::python
