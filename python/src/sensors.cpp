// The sensor pipeline from Python: calibration and file readers, LiDAR projection (sparse depth),
// depth completion (dense depth) and SNE normals, on the CPU reference or a Vulkan device
// (FramePipeline, recorded for the call).
#include <pybind11/stl.h>

#include "binding.hpp"
#include "offnet/evaluation.hpp"
#include "offnet/frame_pipeline.hpp"

namespace offnet::python {

bool parse_format(py::handle format_obj, const std::string& name) {
    const std::string format = cast_arg<std::string>(format_obj, name, "'orfd' or 'kitti'");
    if (format != "orfd" && format != "kitti")
        throw InvalidArgument(name + " must be 'orfd' or 'kitti', got '" + format + "'");
    return format == "kitti";
}

Calib read_calib(const std::string& path, bool kitti) {
    Calib c;
    c.kitti = kitti;
    c.path = path;
    if (kitti)
        c.kitti_calib = read_kitti_calib(path);
    else
        c.orfd = read_orfd_calib(path);
    return c;
}

Calib calib_arg(py::handle calib, py::handle format) {
    const bool given = !format.is_none();
    const bool kitti = given && parse_format(format);
    if (py::isinstance<Calib>(calib)) {
        const Calib& c = calib.cast<const Calib&>();
        if (given && c.kitti != kitti)
            throw InvalidArgument(std::string("calib: a ") + (c.kitti ? "KITTI" : "ORFD") +
                                  " calibration, but format='" + format.cast<std::string>() + "'");  // a str (above)
        return c;
    }
    if (!py::isinstance<py::str>(calib) && !py::hasattr(calib, "__fspath__"))
        throw InvalidArgument("calib: expected a path or an offnet.Calib (offnet.read_calib), got " + type_name(calib));
    const std::string path = path_arg(calib, "calib").string();
    EngineCall unlocked;
    return read_calib(path, kitti);
}

namespace {

// Without the GIL: the CPU reference, or the device (its engine shared and locked).
FrameResults run_pipeline(const FrameConfig& config, const FrameInputs& inputs,
                          const std::optional<std::string>& selector) {
    if (!selector) return CpuFramePipeline(config).run(inputs);
    const std::shared_ptr<SharedEngine> e = engine_for(*selector);
    std::lock_guard<std::mutex> lock(e->mutex);
    return FramePipeline(e->engine, config).run(inputs);
}

// project_lidar and complete_depth: the first stages of the pipeline (sparse, then dense depth).
FrameResults lidar_depth(py::handle points, py::handle calib, py::handle width, py::handle height, py::handle format,
                         py::handle device, bool dense) {
    const PointCloud cloud = points_arg(points, "points");
    const Calib c = calib_arg(calib, format);
    if (width.is_none() != height.is_none()) throw InvalidArgument("give both width and height, or neither");
    if (c.kitti && width.is_none())
        throw InvalidArgument(
            "a KITTI calibration needs the image size: width and height (KITTI images vary by drive)");
    const int w = width.is_none() ? 1280 : cast_arg<int>(width, "width", "an int (pixels)");
    const int h = height.is_none() ? 720 : cast_arg<int>(height, "height", "an int (pixels)");
    require_image_size(w, h, "width x height");  // the CLI's --size bound
    const std::optional<std::string> selector = device_selector(device);
    EngineCall unlocked;
    FrameConfig cfg;
    cfg.width = w, cfg.height = h;
    cfg.compute_normals = false;
    cfg.intrinsics = c.intrinsics();
    cfg.projection = c.projection(w, h);
    if (!selector && !dense) {  // the projection alone: no triangulation
        FrameResults r;
        r.sparse = sparse_depth(project_points(cloud, cfg.projection), w, h);
        return r;
    }
    FrameInputs in;
    in.lidar = &cloud;
    return run_pipeline(cfg, in, selector);
}

py::dict calib_matrices(const Calib& c) {
    auto matrix = [](const double* v, const std::vector<py::ssize_t>& shape) {
        py::array_t<double> a(shape);
        std::copy(v, v + a.size(), a.mutable_data());
        return a;
    };
    if (c.kitti)
        return py::dict(py::arg("P2") = matrix(c.kitti_calib.P2.data(), {3, 4}),
                        py::arg("R0_rect") = matrix(c.kitti_calib.R0_rect.data(), {3, 3}),
                        py::arg("Tr_velo_to_cam") = matrix(c.kitti_calib.Tr_velo_to_cam.data(), {3, 4}));
    return py::dict(py::arg("K") = matrix(c.orfd.K.data(), {3, 3}), py::arg("RT") = matrix(c.orfd.RT.data(), {4, 4}),
                    py::arg("lidar_R") = matrix(c.orfd.lidar_R.data(), {3, 3}),
                    py::arg("lidar_T") = matrix(c.orfd.lidar_T.data(), {3}));
}

}  // namespace

void def_sensors(py::module_& m) {
    py::class_<Calib>(m, "Calib", "A calibration file (offnet.read_calib): ORFD or KITTI.")
        .def_property_readonly("format", [](const Calib& c) { return c.kitti ? "kitti" : "orfd"; })
        .def_readonly("path", &Calib::path)
        .def_property_readonly(
            "intrinsics",
            [](const Calib& c) {
                const CameraIntrinsics i = c.intrinsics();
                return py::dict(py::arg("fx") = i.fx, py::arg("fy") = i.fy, py::arg("cx") = i.cx, py::arg("cy") = i.cy);
            },
            "fx, fy, cx, cy (float32, as read: no SNE cy shift)")
        .def_property_readonly("matrices", &calib_matrices,
                               "ORFD: K, RT, lidar_R, lidar_T; KITTI: P2, R0_rect, Tr_velo_to_cam (float64 copies)")
        .def("__repr__", [](const Calib& c) {
            return std::string("<offnet.Calib ") + (c.kitti ? "kitti " : "orfd ") + c.path + ">";
        });

    m.def(
        "read_calib",
        [](py::handle path, py::handle format) {
            return read_calib(path_arg(path, "path").string(), parse_format(format));
        },
        py::arg("path"), py::arg("format") = py::str("orfd"),
        "An ORFD calib/<ts>.txt (cam_K, cam_RT, lidar_R, lidar_T) or a KITTI calib file (P2, R0_rect, "
        "Tr_velo_to_cam).");
    m.def(
        "read_image",
        [](py::handle path_obj) {
            const Path path = path_arg(path_obj, "path");
            ImageU8 img;
            {
                EngineCall unlocked;
                img = read_image_u8(path.string());
            }
            if (img.channels == 1) return hand_over(std::move(img.data), {img.height, img.width});
            return hand_over(std::move(img.data), {img.height, img.width, 3});
        },
        py::arg("path"),
        "An 8-bit PNG/JPEG: a colour one as H x W x 3 uint8, RGB order (alpha dropped); a single-channel "
        "one (the tool's _mask.png and _prob.png) as H x W uint8.");
    m.def(
        "write_mask",
        [](py::handle path_obj, py::handle mask) {
            const Path path = path_arg(path_obj, "path");
            const ImageU8 img = image_u8_arg(mask, "mask", 1);
            EngineCall unlocked;
            write_image(path.string(), img);
        },
        py::arg("path"), py::arg("mask"),
        "Writes a mask (H x W uint8, as Freespace.run returns it) as `offnet infer` writes <ts>_mask.png, byte "
        "for byte; the format comes from the name's ending (.png, ...), written whole or not at all.");
    m.def(
        "write_overlay",
        [](py::handle path_obj, py::handle image, py::handle mask, py::handle normals) {
            const Path path = path_arg(path_obj, "path");
            const ImageU8 rgb = image_u8_arg(image, "image", 3);
            const ImageU8 mask_picture = image_u8_arg(mask, "mask", 1);
            const py::array n = checked_array(normals, "normals", py::dtype::of<float>(), {3});
            if (n.shape(0) != 3)
                throw InvalidArgument("normals: expected 3 x H x W float32 (offnet.normals), got " +
                                      shape_to_string({n.shape(0), n.shape(1), n.shape(2)}));
            const Tensor normals_tensor = to_tensor(n, {3, n.shape(1), n.shape(2)});
            require_finite_arg(normals_tensor, "normals");
            EngineCall unlocked;
            write_image(path.string(), overlay_picture(rgb, normals_to_rgb_image(normals_tensor), mask_picture));
        },
        py::arg("path"), py::arg("image"), py::arg("mask"), py::arg("normals"),
        "Writes the three-panel picture `offnet infer` writes as <ts>_overlay.png, byte for byte: [image | "
        "normals | image with the mask's freespace in green], each at half the image's size. image: H x W x 3 "
        "uint8 RGB; mask: as Freespace.run returns it (any size: resized nearest to the image's); normals: "
        "3 x H x W float32 (offnet.normals of the frame's dense depth).");
    m.def(
        "read_depth",
        [](py::handle path_obj, py::handle scale_obj) {
            const Path path = path_arg(path_obj, "path");
            const float scale = cast_arg<float>(scale_obj, "scale", "a number");
            Tensor t;
            {
                EngineCall unlocked;
                t = read_depth_png(path.string(), scale);
            }
            return hand_over(std::move(t));
        },
        py::arg("path"), py::arg("scale") = py::float_(256.0),
        "A 16-bit depth PNG as H x W float32 metres = value / scale (256: ORFD; 1000: KITTI road).");
    m.def(
        "read_lidar",
        [](py::handle path_obj, py::handle format) {
            const Path path = path_arg(path_obj, "path");
            const int floats = parse_format(format) ? 4 : 5;
            PointCloud pc;
            {
                EngineCall unlocked;
                pc = read_lidar_bin(path.string(), floats);
            }
            const auto n = static_cast<py::ssize_t>(pc.size());
            return hand_over(std::move(pc.xyz), {n, 3});
        },
        py::arg("path"), py::arg("format") = py::str("orfd"),
        "A LiDAR .bin (5 float32 per point for ORFD, 4 for KITTI) as N x 3 float32 x, y, z; points with a NaN/inf "
        "coordinate are dropped.");

    const char* size_doc =
        " points: N x C float32 (3 <= C <= 16: x, y, z first; e.g. read_lidar, or a raw N x 4 / N x 5 scan). calib: an "
        "offnet.Calib or a path (read as `format`, default 'orfd'). width x height: the image size (default 1280x720 "
        "for ORFD; required for KITTI). device: None/'default' = the default device (the tool's), 'cpu' = the CPU "
        "reference, else that Vulkan device.";
    m.def(
        "project_lidar",
        [](py::handle points, py::handle calib, py::handle width, py::handle height, py::handle format,
           py::handle device) {
            return hand_over(std::move(lidar_depth(points, calib, width, height, format, device, false).sparse));
        },
        py::arg("points"), py::arg("calib"), py::arg("width") = py::none(), py::arg("height") = py::none(),
        py::kw_only(), py::arg("format") = py::none(), py::arg("device") = py::none(),
        (std::string("Sparse depth (H x W float32 metres, 0 = no point): the nearest point per pixel.") + size_doc)
            .c_str());
    m.def(
        "complete_depth",
        [](py::handle points, py::handle calib, py::handle width, py::handle height, py::handle format,
           py::handle device) {
            return hand_over(std::move(lidar_depth(points, calib, width, height, format, device, true).dense));
        },
        py::arg("points"), py::arg("calib"), py::arg("width") = py::none(), py::arg("height") = py::none(),
        py::kw_only(), py::arg("format") = py::none(), py::arg("device") = py::none(),
        (std::string("Dense depth (H x W float32 metres, 0 outside the points' hull): the projected points "
                     "triangulated (Delaunay, as SciPy) and interpolated, as `offnet depth --dense`. It takes the "
                     "points, not a sparse map: the triangulation uses every projected point in scan order.") +
         size_doc)
            .c_str());
    m.def(
        "normals",
        [](py::handle depth, py::handle calib, py::handle format, py::handle sne_obj, py::handle shift_cy,
           py::handle depth_scale, py::handle device) {
            const std::string sne = cast_arg<std::string>(sne_obj, "sne", "'orfd', 'roadseg' or 'two-tap'");
            const Calib c = calib_arg(calib, format);
            const float scale = depth_scale.is_none() ? (c.kitti ? 1000.0f : 256.0f)
                                                      : cast_arg<float>(depth_scale, "depth_scale", "a number");
            if (!(scale > 0)) throw InvalidArgument("depth_scale must be positive");
            const Tensor d = depth_arg(depth, "depth", scale);
            if (sne != "orfd" && sne != "roadseg" && sne != "two-tap")
                throw InvalidArgument("sne must be 'orfd', 'roadseg' or 'two-tap', got '" + sne + "'");
            FrameConfig cfg;
            cfg.width = static_cast<int>(d.dim(1));
            cfg.height = static_cast<int>(d.dim(0));
            cfg.intrinsics = c.intrinsics();
            cfg.shift_cy_by_8 =
                shift_cy.is_none() ? !c.kitti : cast_arg<bool>(shift_cy, "shift_cy", "True, False or None");
            cfg.sne.mask_nonpositive_y = sne == "roadseg";
            if (sne == "two-tap") cfg.sne.gradient = SneGradient::TwoTap;
            const std::optional<std::string> selector = device_selector(device);
            Tensor n;
            {
                EngineCall unlocked;
                FrameInputs in;
                in.dense_depth = &d;
                n = std::move(run_pipeline(cfg, in, selector).normals);
            }
            return hand_over(std::move(n));
        },
        py::arg("depth"), py::arg("calib"), py::kw_only(), py::arg("format") = py::none(),
        py::arg("sne") = py::str("orfd"), py::arg("shift_cy") = py::none(), py::arg("depth_scale") = py::none(),
        py::arg("device") = py::none(),
        "SNE surface normals (3 x H x W float32: nx, ny, nz) of a dense depth: H x W float32 metres, or uint16 depth "
        "PNG values (divided by depth_scale: default 256 for ORFD, 1000 for KITTI). sne: 'orfd' (OFF-Net's, "
        "default), 'roadseg' (SNE-RoadSeg's original: Y <= 0 masked) or 'two-tap'. shift_cy: the ORFD loader's "
        "cy - 8 (default: on for ORFD, off for KITTI), as `offnet normals`.");
}

}  // namespace offnet::python
