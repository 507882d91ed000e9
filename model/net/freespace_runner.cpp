#include <chrono>

#include <opencv2/imgproc.hpp>

#include "offnet/error.hpp"
#include "offnet/frame_pipeline.hpp"
#include "offnet/freespace.hpp"
#include "offnet/sensor_ref.hpp"

namespace offnet {

struct FreespaceRunner::Impl {
    Engine* engine;
    RunnerOptions options;
    std::unique_ptr<Model> cpu_net;
    std::unique_ptr<DeviceModel> gpu_net;
    ModelInfo info;  // of the network (unset for the geometric baseline)
    std::unique_ptr<FramePipeline> gpu_frames;
    FrameConfig frame_config;  // of gpu_frames (re-recorded when a frame's calib or size differs)

    static bool same(const FrameConfig& a, const FrameConfig& b) {
        return a.width == b.width && a.height == b.height && a.intrinsics.fx == b.intrinsics.fx &&
               a.intrinsics.fy == b.intrinsics.fy && a.intrinsics.cx == b.intrinsics.cx &&
               a.intrinsics.cy == b.intrinsics.cy && a.shift_cy_by_8 == b.shift_cy_by_8 &&
               std::equal(std::begin(a.projection.M), std::end(a.projection.M), std::begin(b.projection.M)) &&
               std::equal(std::begin(a.projection.keep_row), std::end(a.projection.keep_row),
                          std::begin(b.projection.keep_row)) &&
               a.net_width == b.net_width && a.net_height == b.net_height && a.sne.gradient == b.sne.gradient &&
               a.sne.mask_nonpositive_y == b.sne.mask_nonpositive_y;
    }
};

FreespaceRunner::FreespaceRunner(Engine* engine, const StateDict* weights, const RunnerOptions& options)
    : impl_(std::make_unique<Impl>()) {
    impl_->engine = engine;
    impl_->options = options;
    // The CLI's --size bound, for every caller: Python's size= among them.
    require_image_size(options.net_width, options.net_height, "network size");
    if (options.geometric)
        require(options.net_width % 32 == 0 && options.net_height % 32 == 0 && options.net_width >= 32 &&
                    options.net_height >= 32,
                "network size " + std::to_string(options.net_width) + "x" + std::to_string(options.net_height) +
                    " is not a multiple of 32 (e.g. 1280x704)");
    if (!options.geometric) {
        require(weights != nullptr, "a network needs --weights (or use --model geometric)");
        require(engine || !options.fp16_storage, "fp16 storage needs a Vulkan device (not the CPU reference)");
        impl_->info = identify_model(*weights);
        impl_->info.check_size(options.net_width, options.net_height);
        const std::string mismatch = depth_input_mismatch(impl_->info, options.depth_input, "--depth-input");
        require(mismatch.empty(), mismatch);
        if (engine) {
            GpuNetworkOptions net_options;
            net_options.fp16_storage = options.fp16_storage;
            // Building the model allocates every buffer and records every dispatch: a size the device
            // cannot hold fails here, before any frame (load_device_model names the size).
            impl_->gpu_net = load_device_model(*engine, *weights, options.net_width, options.net_height, net_options);
        } else {
            impl_->cpu_net = load_cpu_model(*weights);
        }
    }
}

std::string depth_input_mismatch(const ModelInfo& model, DepthInput depth_input, const std::string& flag) {
    if (depth_input == DepthInput::Auto || model.second_input == SecondInput::Depth) return "";
    return model.name + " takes normals, not a depth input: " + flag + " does not apply";
}

FreespaceRunner::~FreespaceRunner() = default;

bool FreespaceRunner::wants_sparse_depth() const {
    const ModelInfo* m = model();
    if (!m || m->second_input != SecondInput::Depth) return false;
    const DepthInput d = impl_->options.depth_input;
    return d == DepthInput::Sparse || (d == DepthInput::Auto && m->sparse_depth_by_default);
}
const RunnerOptions& FreespaceRunner::options() const { return impl_->options; }
const ModelInfo* FreespaceRunner::model() const { return impl_->options.geometric ? nullptr : &impl_->info; }

Tensor depth_network_input(const Tensor& depth_m, float png_scale, int net_width, int net_height) {
    // RoadSeg's depth loader: the uint16 PNG value / 65535, cv2.resize (bilinear) to the network
    // size. The PNG value is metres * png_scale (ORFD 256, KITTI 1000).
    require(depth_m.rank() == 2, "depth input: expected an H x W depth map, got " + depth_m.shape_str());
    const int h = static_cast<int>(depth_m.dim(0)), w = static_cast<int>(depth_m.dim(1));
    cv::Mat scaled(h, w, CV_32F);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) scaled.at<float>(y, x) = depth_m.data[int64_t(y) * w + x] * png_scale / 65535.0f;
    cv::Mat resized;
    cv::resize(scaled, resized, cv::Size(net_width, net_height), 0, 0, cv::INTER_LINEAR);
    Tensor out({1, 1, net_height, net_width});
    for (int y = 0; y < net_height; ++y)
        for (int x = 0; x < net_width; ++x) out.data[int64_t(y) * net_width + x] = resized.at<float>(y, x);
    return out;
}

LoadedFrame FreespaceRunner::load(const FrameFiles& files) const {
    const RunnerOptions& opt = impl_->options;
    LoadedFrame f;
    f.files = files;
    f.rgb = read_rgb(files.image);
    if (is_camera_yaml(files.calib)) {
        const CameraYaml c = read_camera_yaml(files.calib);
        require(c.width == f.rgb.width && c.height == f.rgb.height,
                files.calib + ": the camera is " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                    ", the image " + files.image + " is " + std::to_string(f.rgb.width) + "x" +
                    std::to_string(f.rgb.height));
        f.intrinsics = c.intrinsics();
        f.camera_yaml = true;
        if (files.depth.empty()) f.projection = camera_projection(c, f.rgb.width, f.rgb.height);
    } else if (opt.kitti) {
        KittiCalib c = read_kitti_calib(files.calib);
        f.intrinsics = c.intrinsics();
        if (files.depth.empty()) f.projection = kitti_projection(c, f.rgb.width, f.rgb.height);
    } else {
        OrfdCalib c = read_orfd_calib(files.calib);
        f.intrinsics = c.intrinsics();
        if (files.depth.empty()) f.projection = orfd_projection(c, f.rgb.width, f.rgb.height);
    }
    if (!files.depth.empty() && wants_sparse_depth()) {
        // A sparse-depth model on a dense-depth frame: the frame's own sparse depth PNG.
        require(!files.sparse.empty(), "frame '" + files.name + "': " + model()->name +
                                           " takes sparse depth (--depth-input sparse): give a LiDAR scan or a "
                                           "sparse depth PNG (ORFD sparse_depth/), or use --depth-input dense");
        f.sparse = read_depth_png(files.sparse, opt.kitti ? 1000.0f : 256.0f);
        require(f.sparse.dim(0) == f.rgb.height && f.sparse.dim(1) == f.rgb.width,
                files.sparse + ": sparse depth is " + std::to_string(f.sparse.dim(1)) + "x" +
                    std::to_string(f.sparse.dim(0)) + " but the image is " + std::to_string(f.rgb.width) + "x" +
                    std::to_string(f.rgb.height));
    }
    if (!files.depth.empty()) {
        f.depth = read_depth_png(files.depth, opt.kitti ? 1000.0f : 256.0f);
        f.has_depth = true;
        require(f.depth.dim(0) == f.rgb.height && f.depth.dim(1) == f.rgb.width,
                files.depth + ": depth is " + std::to_string(f.depth.dim(1)) + "x" + std::to_string(f.depth.dim(0)) +
                    " but the image " + files.image + " is " + std::to_string(f.rgb.width) + "x" +
                    std::to_string(f.rgb.height));
    } else {
        require(!files.lidar.empty(), "frame '" + files.name + "' has neither a dense depth nor a LiDAR scan");
        f.cloud = read_point_cloud(files.lidar, opt.kitti ? 4 : 5);
    }
    return f;
}

PreparedFrame FreespaceRunner::prepare(LoadedFrame frame) {
    const RunnerOptions& opt = impl_->options;
    PreparedFrame p;
    p.rgb = std::move(frame.rgb);
    p.intrinsics = frame.intrinsics;
    FrameConfig cfg;
    cfg.width = p.rgb.width;
    cfg.height = p.rgb.height;
    cfg.net_width = opt.net_width;
    cfg.net_height = opt.net_height;
    // ORFD's loader shifts cy by -8 for its own camera; a camera_info YAML is taken as it is.
    cfg.shift_cy_by_8 = !opt.kitti && !frame.camera_yaml;
    cfg.intrinsics = frame.intrinsics;
    cfg.projection = frame.projection;
    // SNE-RoadSeg was trained on its own SNE: on KITTI road that masks Y <= 0 (ORFD's copy does not).
    const ModelInfo* m = model();
    cfg.sne.mask_nonpositive_y = opt.kitti && m && m->kitti_sne_masks_up;
    FrameInputs in;
    in.rgb = &p.rgb;
    if (frame.has_depth)
        in.dense_depth = &frame.depth;
    else
        in.lidar = &frame.cloud;
    if (impl_->engine) {
        if (!impl_->gpu_frames || !Impl::same(impl_->frame_config, cfg)) {
            impl_->gpu_frames = std::make_unique<FramePipeline>(*impl_->engine, cfg);
            impl_->frame_config = cfg;
        }
        p.sensor = impl_->gpu_frames->run(in, true);
    } else {
        CpuFramePipeline cpu(cfg);
        p.sensor = cpu.run(in, true);
    }
    if (!frame.sparse.data.empty()) p.sensor.sparse = std::move(frame.sparse);
    return p;
}

FrameOutput FreespaceRunner::finish(PreparedFrame frame) {
    const RunnerOptions& opt = impl_->options;
    FrameOutput out;
    out.rgb = std::move(frame.rgb);
    const CameraIntrinsics true_intr = frame.intrinsics;
    FrameResults& fr = frame.sensor;
    out.times = std::move(fr.stage_times);
    auto t0 = std::chrono::steady_clock::now();
    const int w4 = opt.net_width / 4, h4 = opt.net_height / 4;  // the geometric baseline's output size
    if (opt.geometric) {
        GeometricResult g = geometric_freespace(fr.dense, fr.normals, true_intr, opt.geometric_params);
        out.prediction.w4 = w4;
        out.prediction.h4 = h4;
        out.prediction.class_map = class_map_at(g.class_map, g.width, g.height, w4, h4);
        // The baseline has no probabilities: its 0/1 decision serves as one.
        out.prediction.probability.assign(out.prediction.class_map.begin(), out.prediction.class_map.end());
    } else {
        const bool depth = impl_->info.second_input == SecondInput::Depth;
        if (depth && wants_sparse_depth())
            require(!fr.sparse.data.empty(), "frame has no sparse depth for " + impl_->info.name);
        // Normals go in as the pipeline made them; a depth input is made here (no copy of sn).
        const Tensor depth_input =
            depth ? depth_network_input(wants_sparse_depth() ? fr.sparse : fr.dense, opt.kitti ? 1000.0f : 256.0f,
                                        opt.net_width, opt.net_height)
                  : Tensor();
        const Tensor& second = depth ? depth_input : fr.sn;
        out.logits = impl_->gpu_net ? impl_->gpu_net->forward(fr.rgb, second) : impl_->cpu_net->forward(fr.rgb, second);
        out.prediction = prediction_from_logits(out.logits);
    }
    out.times.push_back({opt.geometric ? "geometric" : "network",
                         std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count()});
    out.normals = std::move(fr.normals);  // after the geometric baseline, which reads them
    return out;
}

}  // namespace offnet
