// offnet.Freespace: a whole frame from numpy arrays (image, LiDAR points or dense depth, calib)
// through FreespaceRunner, as `offnet infer` runs it: the same LoadedFrame the tool reads from its
// files, the same class mask picture. run_many() runs frames in sequence mode (offnet::run_sequence,
// as infer does) and stops between two of them on Ctrl-C (KeyboardInterrupt).
#include <pybind11/stl.h>

#include <algorithm>

#include "binding.hpp"
#include "offnet/freespace.hpp"

namespace offnet::python {
namespace {

struct PyFreespace {
    std::shared_ptr<SharedEngine> engine;  // declared first: the runner is released before it
    std::unique_ptr<FreespaceRunner> runner;
    std::mutex mutex;  // a runner runs one frame at a time
    // Freed (GIL held) once no other thread works on the device: a thread holding the device's
    // mutex never waits for the GIL, so this waits at most for that work, never deadlocks.
    ~PyFreespace() {
        if (!engine) return;
        std::lock_guard<std::mutex> lock(engine->mutex);
        runner.reset();
    }
};

// How a frame's second array was given: positionally (points_or_depth, told apart by its shape),
// or by keyword, which says what it is.
enum class SensorArg { Guess, Points, Depth };

// The frame's second array and what it is: exactly one of points_or_depth, points= and depth=.
std::pair<py::handle, SensorArg> sensor_arg(py::handle points_or_depth, py::handle points, py::handle depth,
                                            const std::string& prefix) {
    const int given = int(!points_or_depth.is_none()) + int(!points.is_none()) + int(!depth.is_none());
    if (given != 1)
        throw InvalidArgument(prefix + (given == 0 ? "expected LiDAR points or a depth map: points_or_depth, points= "
                                                     "or depth="
                                                   : "points_or_depth, points= and depth= exclude each other: give "
                                                     "one"));
    if (!points.is_none()) return {points, SensorArg::Points};
    if (!depth.is_none()) return {depth, SensorArg::Depth};
    return {points_or_depth, SensorArg::Guess};
}

// Points are N x C float32 with C <= kMaxPointFields; any other 2-D array is a depth map (uint16
// PNG values, or float32 metres), which must then be of the image's size. A float32 depth map of
// another size with 3..kMaxPointFields columns has a point list's shape: depth= says which it is.
bool looks_like_depth(py::handle a_obj, const ImageU8& rgb) {
    if (!py::isinstance<py::array>(a_obj)) return false;
    const auto a = py::reinterpret_borrow<py::array>(a_obj);
    const bool image_sized = a.ndim() == 2 && a.shape(0) == rgb.height && a.shape(1) == rgb.width;
    // (Fewer than 3 fields: points, refused as such by points_arg.)
    const bool point_list =
        a.ndim() == 2 && a.dtype().num() == py::dtype::of<float>().num() && a.shape(1) <= kMaxPointFields;
    return image_sized || (a.ndim() == 2 && !point_list);
}

// A frame from arrays, as FreespaceRunner::load makes it from files. `prefix` names the frame in
// messages ("" for run, "frames[i]: " for run_many).
LoadedFrame frame_arg(const FreespaceRunner& runner, py::handle image, std::pair<py::handle, SensorArg> sensor,
                      py::handle calib, py::handle sparse, const std::string& prefix) {
    if (calib.is_none()) throw InvalidArgument(prefix + "calib: expected a calibration path or an offnet.Calib");
    const RunnerOptions& opt = runner.options();
    const float png_scale = opt.kitti ? 1000.0f : 256.0f;
    LoadedFrame f;
    f.files.name = prefix.empty() ? "frame" : prefix.substr(0, prefix.size() - 2);
    f.rgb = image_u8_arg(image, prefix + "image", 3);
    const Calib c = calib_arg(calib, py::str(opt.kitti ? "kitti" : "orfd"));
    f.intrinsics = c.intrinsics();
    auto same_size = [&](const Tensor& t, const std::string& what) {
        if (t.dim(0) != f.rgb.height || t.dim(1) != f.rgb.width)
            throw InvalidArgument(prefix + what + " is " + std::to_string(t.dim(1)) + "x" + std::to_string(t.dim(0)) +
                                  " but the image is " + std::to_string(f.rgb.width) + "x" +
                                  std::to_string(f.rgb.height));
    };
    const auto [array, kind] = sensor;
    const bool is_depth = kind == SensorArg::Depth || (kind == SensorArg::Guess && looks_like_depth(array, f.rgb));
    if (is_depth) {
        f.depth = depth_arg(array, prefix + "depth", png_scale);
        try {
            same_size(f.depth, "depth");
        } catch (const InvalidArgument& e) {
            if (kind == SensorArg::Depth) throw;
            throw InvalidArgument(std::string(e.what()) + " (LiDAR points would be N x C float32, C in [3, " +
                                  std::to_string(kMaxPointFields) + "])");
        }
        f.has_depth = true;
    } else {
        f.cloud = points_arg(array, prefix + "points");
        f.projection = c.projection(f.rgb.width, f.rgb.height);
    }
    const bool takes_sparse = f.has_depth && runner.wants_sparse_depth();
    if (!sparse.is_none() && !takes_sparse)
        throw InvalidArgument(
            prefix + "sparse: " + (runner.model() ? runner.model()->name : std::string("the geometric baseline")) +
            (f.has_depth ? " takes no sparse depth (it is for a sparse-depth model on a dense-depth "
                           "frame)"
                         : " makes the sparse depth from the LiDAR points: sparse= does not apply"));
    if (takes_sparse) {
        // A sparse-depth model on a dense-depth frame: the frame's own sparse depth (ORFD sparse_depth/).
        if (sparse.is_none())
            throw InvalidArgument(prefix + runner.model()->name +
                                  " takes sparse depth: give LiDAR points, or sparse= (a sparse depth map, e.g. ORFD "
                                  "sparse_depth/), or make the Freespace with depth_input='dense'");
        f.sparse = depth_arg(sparse, prefix + "sparse", png_scale);
        same_size(f.sparse, "sparse");
    }
    return f;
}

// A frame's results as `offnet infer` writes them, still in C++ (made without the GIL).
struct FramePictures {
    ImageU8 mask;
    std::vector<float> prob;
    Tensor logits;
};

FramePictures pictures_of(FrameOutput& out) {
    const Prediction& p = out.prediction;
    FramePictures r;
    // The pixels of `offnet infer`'s <ts>_mask.png.
    r.mask = class_mask_picture(p.class_map, p.w4, p.h4, out.rgb.width, out.rgb.height);
    r.prob = probability_at_size(p.probability, p.w4, p.h4, out.rgb.width, out.rgb.height);
    r.logits = std::move(out.logits);
    return r;
}

// (mask, prob) or (mask, prob, logits).
py::tuple to_python(FramePictures&& r, bool with_logits) {
    const int h = r.mask.height, w = r.mask.width;
    py::array m = hand_over(std::move(r.mask.data), {h, w});
    py::array probability = hand_over(std::move(r.prob), {h, w});
    if (!with_logits) return py::make_tuple(m, probability);
    py::object logits = r.logits.numel() ? py::object(hand_over(std::move(r.logits))) : py::none();
    return py::make_tuple(m, probability, logits);
}

// The runner's and the device's locks, taken without the GIL (EngineCall first).
struct RunnerLock {
    explicit RunnerLock(PyFreespace& fs) : runner(fs.mutex) {
        if (fs.engine) device = std::unique_lock<std::mutex>(fs.engine->mutex);
    }
    std::lock_guard<std::mutex> runner;
    std::unique_lock<std::mutex> device;
};

// One frame: (mask, prob) or (mask, prob, logits).
py::tuple run_frame(PyFreespace& fs, LoadedFrame&& frame, bool with_logits) {
    FramePictures r;
    {
        EngineCall unlocked;
        RunnerLock lock(fs);
        FrameOutput out = fs.runner->run(std::move(frame));
        r = pictures_of(out);
    }
    return to_python(std::move(r), with_logits);
}

// run_many converts this many frames' arrays at a time (with the GIL), then runs them in sequence
// mode without it: the copies of at most this many frames are held at once.
constexpr size_t kRunManyChunk = 8;

// A run_many frame given as a dict: run()'s arguments by name.
LoadedFrame frame_of_dict(const PyFreespace& fs, const py::dict& d, const std::string& prefix) {
    static const std::vector<std::string> kKeys = {"image", "points_or_depth", "points", "depth", "calib", "sparse"};
    for (const auto& [key, value] : d) {
        (void)value;
        const std::string k = py::isinstance<py::str>(key) ? key.cast<std::string>() : std::string();
        if (std::find(kKeys.begin(), kKeys.end(), k) == kKeys.end())
            throw InvalidArgument(prefix + "unknown key " + std::string(py::repr(key)) +
                                  " (expected image, points_or_depth, points, depth, calib, sparse)");
    }
    auto get = [&](const char* k) -> py::object { return d.contains(k) ? py::object(d[k]) : py::object(py::none()); };
    const py::object image = get("image");
    if (image.is_none()) throw InvalidArgument(prefix + "image: missing");
    return frame_arg(*fs.runner, image, sensor_arg(get("points_or_depth"), get("points"), get("depth"), prefix),
                     get("calib"), get("sparse"), prefix);
}

LoadedFrame frame_item(const PyFreespace& fs, py::handle item, size_t index) {
    const std::string prefix = "frames[" + std::to_string(index) + "]: ";
    if (py::isinstance<py::dict>(item)) return frame_of_dict(fs, py::reinterpret_borrow<py::dict>(item), prefix);
    if (!py::isinstance<py::sequence>(item) || py::isinstance<py::str>(item) || py::len(item) < 3 || py::len(item) > 4)
        throw InvalidArgument(prefix +
                              "expected a tuple (image, points_or_depth, calib[, sparse]) or a dict of run()'s "
                              "arguments");
    const auto t = py::reinterpret_borrow<py::sequence>(item);
    return frame_arg(*fs.runner, t[0], sensor_arg(t[1], py::none(), py::none(), prefix), t[2],
                     t.size() > 3 ? py::object(t[3]) : py::object(py::none()), prefix);
}

// Sequence mode (offnet::run_sequence): frame i+1's sensor pipeline runs on a worker thread while
// the network runs frame i. Ctrl-C stops it between two frames (EngineCall's InterruptScope:
// run_sequence then throws Interrupted, a KeyboardInterrupt), and between two chunks.
py::list run_many(PyFreespace& fs, const py::iterable& frames, bool with_logits) {
    py::list results;
    py::iterator it = py::iter(frames);
    for (size_t first = 0;;) {
        std::vector<LoadedFrame> chunk;
        for (; chunk.size() < kRunManyChunk && it != py::iterator::sentinel(); ++it)
            chunk.push_back(frame_item(fs, *it, first + chunk.size()));
        // A Ctrl-C while the GIL was held (here, or between two chunks) went to Python's handler.
        if (PyErr_CheckSignals() != 0) throw py::error_already_set();
        if (chunk.empty()) return results;
        std::vector<FramePictures> done(chunk.size());
        {
            EngineCall unlocked;
            RunnerLock lock(fs);
            SequenceCallbacks c;
            c.stop_at_first_error = true;  // an error raises, as run() would
            c.load = [&](size_t k) { return std::move(chunk[k]); };
            c.done = [&](size_t k, FrameOutput& out) { done[k] = pictures_of(out); };
            c.skipped = [&](size_t k, const std::string& why) {
                throw Error("frames[" + std::to_string(first + k) + "]: " + why);
            };
            run_sequence(*fs.runner, chunk.size(), c);
        }
        for (FramePictures& r : done) results.append(to_python(std::move(r), with_logits));
        first += chunk.size();
    }
}

// Every argument is taken as a Python object and converted here, so that a wrong type or an
// out-of-range int is an InvalidArgument naming it (pybind11's own conversion names neither).
std::unique_ptr<PyFreespace> make_freespace(py::handle weights, py::handle model, py::handle device,
                                            py::handle size_obj, py::handle format_obj, py::handle depth_input_obj,
                                            py::handle fp16_obj, py::handle max_angle_obj, py::handle max_height_obj,
                                            py::handle ransac_obj) {
    const std::pair<int, int> size = size_arg(size_obj, "size");
    const std::string depth_input =
        cast_arg<std::string>(depth_input_obj, "depth_input", "'auto', 'sparse' or 'dense'");
    const bool fp16 = cast_arg<bool>(fp16_obj, "fp16_storage", "True or False");
    const float max_angle = cast_arg<float>(max_angle_obj, "max_angle", "a number");
    const float max_height = cast_arg<float>(max_height_obj, "max_height", "a number");
    const int ransac_iterations = cast_arg<int>(ransac_obj, "ransac_iterations", "an int");
    RunnerOptions o;
    const std::string kind = model.is_none() ? (weights.is_none() ? "geometric" : "network")
                                             : cast_arg<std::string>(model, "model", "'network' or 'geometric'");
    if (kind != "network" && kind != "geometric")
        throw InvalidArgument("model must be 'network' or 'geometric', got '" + kind + "'");
    o.geometric = kind == "geometric";
    o.kitti = parse_format(format_obj);
    std::tie(o.net_width, o.net_height) = size;
    o.fp16_storage = fp16;
    if (depth_input != "auto" && depth_input != "sparse" && depth_input != "dense")
        throw InvalidArgument("depth_input must be 'auto', 'sparse' or 'dense', got '" + depth_input + "'");
    o.depth_input = depth_input == "sparse"  ? DepthInput::Sparse
                    : depth_input == "dense" ? DepthInput::Dense
                                             : DepthInput::Auto;
    o.geometric_params.max_angle_deg = max_angle;
    o.geometric_params.max_height_m = max_height;
    o.geometric_params.ransac_iterations = ransac_iterations;
    if (!(max_angle > 0 && max_angle <= 90)) throw InvalidArgument("max_angle: expected degrees in (0, 90]");
    if (!(max_height > 0)) throw InvalidArgument("max_height: expected metres > 0");
    if (ransac_iterations < 1 || ransac_iterations > kMaxRansacIterations)
        throw InvalidArgument("ransac_iterations: expected 1.." + std::to_string(kMaxRansacIterations) + ", got " +
                              std::to_string(ransac_iterations));
    const std::optional<std::string> selector = device_selector(device);
    if (!selector && fp16) throw InvalidArgument("fp16_storage needs a Vulkan device (not the CPU reference)");

    StateDict loaded;
    const StateDict* state = nullptr;
    if (!o.geometric) {
        if (weights.is_none())
            throw InvalidArgument(
                "a network needs weights (a checkpoint path or an offnet.Model), or model='geometric'");
        state = model_state(weights);
        if (!state && !py::isinstance<py::str>(weights) && !py::hasattr(weights, "__fspath__"))
            throw InvalidArgument("weights: expected a checkpoint path or an offnet.Model, got " + type_name(weights));
        if (!state) {
            const std::string path = path_arg(weights, "weights").string();
            EngineCall unlocked;
            // The size is checked on the entries, before a large checkpoint's data is read.
            loaded = load_checkpoint(path, [&](const StateDict& shapes) {
                const ModelInfo info = identify_model(shapes);
                try {
                    info.check_size(o.net_width, o.net_height);
                } catch (const Error& e) {
                    throw InvalidArgument("size " + std::to_string(o.net_width) + "x" + std::to_string(o.net_height) +
                                          ": " + e.what());
                }
            });
            state = &loaded;
        }
    }
    // The sizes and options the runner would refuse, as argument errors (the runner's messages).
    const std::string wxh = std::to_string(o.net_width) + "x" + std::to_string(o.net_height);
    if (o.geometric && o.depth_input != DepthInput::Auto)
        throw InvalidArgument("depth_input does not apply to model='geometric' (the baseline runs no network)");
    if (o.geometric && (o.net_width % 32 || o.net_height % 32 || o.net_width < 32 || o.net_height < 32))
        throw InvalidArgument("size " + wxh + ": the geometric baseline takes multiples of 32 (e.g. 1280x704)");
    if (state) {
        const ModelInfo info = identify_model(*state);
        try {
            info.check_size(o.net_width, o.net_height);
        } catch (const Error& e) {
            throw InvalidArgument("size " + wxh + ": " + e.what());
        }
        const std::string mismatch = depth_input_mismatch(info, o.depth_input, "depth_input");
        if (!mismatch.empty()) throw InvalidArgument(mismatch);
    }
    auto fs = std::make_unique<PyFreespace>();
    EngineCall unlocked;  // opens the device, uploads the weights, records the passes
    if (selector) fs->engine = engine_for(*selector);
    std::unique_lock<std::mutex> device_lock;
    if (fs->engine) device_lock = std::unique_lock<std::mutex>(fs->engine->mutex);
    fs->runner = std::make_unique<FreespaceRunner>(fs->engine ? &fs->engine->engine : nullptr, state, o);
    return fs;
}

}  // namespace

void def_freespace(py::module_& m) {
    py::class_<PyFreespace>(m, "Freespace",
                            "Freespace detection of whole frames, as `offnet infer` does it: the sensor pipeline, "
                            "then a network (or the geometric baseline).")
        .def(py::init(&make_freespace), py::arg("weights") = py::none(), py::kw_only(), py::arg("model") = py::none(),
             py::arg("device") = py::none(), py::arg("size") = py::make_tuple(1280, 704),
             py::arg("format") = py::str("orfd"), py::arg("depth_input") = py::str("auto"),
             py::arg("fp16_storage") = py::bool_(false), py::arg("max_angle") = py::float_(20.0),
             py::arg("max_height") = py::float_(0.25), py::arg("ransac_iterations") = py::int_(200),
             "weights: a checkpoint path or an offnet.Model; None = the geometric baseline. model: 'network' or "
             "'geometric' (default: network when weights are given). device: None/'default' = the default "
             "device (the tool's), 'cpu' = the CPU reference, an index or a name substring = that Vulkan device. size: "
             "the network's (width, height). "
             "format: 'orfd' or 'kitti' (calibration, depth PNG scale 256 / 1000, SNE variant). depth_input: a "
             "depth model's depth ('auto', 'sparse', 'dense'). max_angle, max_height, ransac_iterations: the "
             "geometric baseline's thresholds (--max-angle, --max-height, --ransac-iterations).")
        .def(
            "run",
            [](PyFreespace& fs, py::handle image, py::handle points_or_depth, py::handle calib, py::handle points,
               py::handle depth, py::handle sparse, bool logits) {
                return run_frame(fs,
                                 frame_arg(*fs.runner, image, sensor_arg(points_or_depth, points, depth, ""), calib,
                                           sparse, ""),
                                 logits);
            },
            py::arg("image"), py::arg("points_or_depth") = py::none(), py::arg("calib") = py::none(), py::kw_only(),
            py::arg("points") = py::none(), py::arg("depth") = py::none(), py::arg("sparse") = py::none(),
            py::arg("logits") = false,
            "One frame -> (mask, prob), or (mask, prob, logits) with logits=True.\n"
            "image: H x W x 3 uint8 RGB (offnet.read_image). points_or_depth: LiDAR points, N x C float32 (3 <= C <= "
            "16, "
            "x, y, z first: a raw N x 4 / N x 5 scan or offnet.read_lidar), or a dense depth of the image's H x W: "
            "float32 metres (offnet.read_depth) or uint16 depth PNG values (divided by 256 for ORFD, 1000 for "
            "KITTI), told apart by shape. points= or depth= instead say which it is (a float32 depth map with 3 to "
            "16 columns has a point list's shape). calib: a path or an offnet.Calib of the Freespace's format. "
            "sparse: a depth model's sparse depth on a dense-depth frame (H x W, as depth).\n"
            "mask: H x W uint8 at the image's size, 255 = traversable (the pixels of `offnet infer`'s _mask.png). "
            "prob: H x W float32 at the mask's size: the softmax probability of class 1 (the geometric baseline's "
            "0/1 decision), resized bilinearly (OpenCV INTER_LINEAR) from the network's output size (H/4 x W/4 "
            "of size for OFF-Net and the geometric baseline, size for SNE-RoadSeg and FuseNet). logits: the "
            "network's output at that size, 1 x classes x h x w float32 (None for the geometric baseline).")
        .def("run_many", &run_many, py::arg("frames"), py::kw_only(), py::arg("logits") = false,
             "run() over an iterable of (image, points_or_depth, calib[, sparse]) tuples, or of dicts of run()'s "
             "frame arguments (image, points or depth or points_or_depth, calib, sparse; logits= is run_many's "
             "own); a list of the results. "
             "Sequence mode, as `offnet infer` runs a folder: the next frame's sensor pipeline (LiDAR projection, "
             "triangulation, normals) runs on a second thread while the network runs this one. "
             "Ctrl-C (KeyboardInterrupt) stops it between two frames; the Freespace stays usable.")
        .def_property_readonly("model",
                               [](const PyFreespace& fs) -> py::object {
                                   const ModelInfo* info = fs.runner->model();
                                   return info ? py::cast(*info) : py::none();
                               })
        .def_property_readonly("device",
                               [](const PyFreespace& fs) {
                                   return fs.engine ? fs.engine->engine.device().name : std::string("CPU reference");
                               })
        .def_property_readonly("size",
                               [](const PyFreespace& fs) {
                                   return std::make_pair(fs.runner->options().net_width,
                                                         fs.runner->options().net_height);
                               })
        .def_property_readonly("format",
                               [](const PyFreespace& fs) { return fs.runner->options().kitti ? "kitti" : "orfd"; });
}

}  // namespace offnet::python
