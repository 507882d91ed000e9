// FramePipeline (GPU) and CpuFramePipeline (reference/ops twin); see include/offnet/frame_pipeline.hpp.
#include "model/net/engine_gpu.hpp"
#include "offnet/frame_pipeline.hpp"

#include <chrono>
#include <cmath>

#include "host/gpu_tensor.hpp"
#include "host/ops/gpu_ops.hpp"
#include "host/ops/sensor_ops.hpp"
#include "offnet/device.hpp"
#include "offnet/error.hpp"

namespace offnet {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

void check_inputs(const FrameConfig& c, const FrameInputs& in) {
    require((in.lidar != nullptr) != (in.dense_depth != nullptr),
            "frame pipeline: give exactly one of a LiDAR scan and a dense depth map");
    if (in.dense_depth)
        require(in.dense_depth->rank() == 2 && in.dense_depth->dim(0) == c.height && in.dense_depth->dim(1) == c.width,
                "frame pipeline: dense depth " + in.dense_depth->shape_str() + " does not match the configured " +
                    std::to_string(c.width) + "x" + std::to_string(c.height));
    if (in.rgb)
        require(in.rgb->channels == 3 && in.rgb->width > 0 && in.rgb->height > 0 &&
                    in.rgb->data.size() == size_t(in.rgb->width) * in.rgb->height * 3,
                "frame pipeline: the RGB image must be a non-empty 3-channel HWC image");
}

// A frame's largest buffer is its surface normals, 3 float32 a pixel, bound whole by the SNE and
// resize shaders. A size past the device's maxStorageBufferRange is refused here, before any
// allocation, in the user's terms (the dispatch check would name a buffer and a shader).
void require_frame_fits(const FrameConfig& c, const DeviceInfo& device) {
    const uint64_t pixels = uint64_t(c.width) * c.height;
    const uint64_t most = device.max_storage_buffer_range / (3 * sizeof(float));
    if (pixels <= most) return;
    const double scale = std::sqrt(double(most) / double(pixels));  // the same aspect ratio, fitting
    const int w = static_cast<int>(c.width * scale), h = static_cast<int>(c.height * scale);
    throw Error("image size " + std::to_string(c.width) + "x" + std::to_string(c.height) + " (" +
                std::to_string(pixels) + " pixels) is more than device '" + device.name +
                "' takes in one frame: at most " + std::to_string(most) + " pixels (its maxStorageBufferRange, " +
                std::to_string(device.max_storage_buffer_range) +
                " bytes, holds a frame's surface normals at 12 bytes a pixel), e.g. " + std::to_string(w) + "x" +
                std::to_string(h) + "; give a smaller size, or run the CPU reference (--cpu)");
}

}  // namespace

void require_image_size(int width, int height, const std::string& what) {
    const std::string wxh = std::to_string(width) + "x" + std::to_string(height);
    if (width <= 0 || height <= 0) throw InvalidArgument(what + " " + wxh + ": width and height must be positive");
    if (int64_t(width) * height > (int64_t(1) << 26) || width > 16384 || height > 16384)
        throw InvalidArgument(what + " " + wxh + ": at most 8192x8192 pixels (67108864) and 16384 on a side");
}

void check_frame_config(const FrameConfig& c) {
    require_image_size(c.width, c.height, "image size");
    require(c.intrinsics.fx > 0 && c.intrinsics.fy > 0, "frame pipeline: intrinsics need fx, fy > 0");
    require(c.projection.width == 0 || (c.projection.width == c.width && c.projection.height == c.height),
            "frame pipeline: the projection's image size differs from the sensor size");
    require((c.net_width == 0 && c.net_height == 0) ||
                (c.net_width > 0 && c.net_height > 0 && c.net_width % 16 == 0 && c.net_height % 16 == 0),
            "frame pipeline: network size must be positive multiples of 16 (or 0x0 for none), got " +
                std::to_string(c.net_width) + "x" + std::to_string(c.net_height));
}

// ------------------------------------------------------------------------------------ GPU

struct FramePipeline::Impl {
    Engine& engine;
    gpu::Gpu& g;
    FrameConfig cfg;
    gpu::PointBuffer points;
    gpu::TriangleBuffer tris;
    gpu::GpuTensor keys, sparse, owner, dense, normals, sn, rgb;
    gpu::RgbSource rgb_src;
    gpu::ResizeTable sn_table;
    std::unique_ptr<vk::CommandSequence> project_seq, frame_seq;
    // What frame_seq was recorded for: lidar (rasterize) or dense input, and whether it prepares
    // rgb (a dense-depth frame with an image). Both sequences are dropped when the rgb source
    // is reallocated, so its size needs no record.
    bool frame_lidar = false;
    bool frame_prepares_rgb = false;
    int recordings = 0;

    Impl(Engine& e, const FrameConfig& c) : engine(e), g(engine_gpu(e)), cfg(c) {
        check_frame_config(cfg);
        require_frame_fits(cfg, g.ctx.info());
        const int64_t H = cfg.height, W = cfg.width;
        keys = gpu::empty(g, {H, W}, "frame.keys");
        sparse = gpu::empty(g, {H, W}, "frame.sparse");
        owner = gpu::empty(g, {H, W}, "frame.owner");
        dense = gpu::empty(g, {H, W}, "frame.dense");
        normals = gpu::empty(g, {3, H, W}, "frame.normals");
        if (cfg.net_width > 0) {
            sn = gpu::empty(g, {1, 3, cfg.net_height, cfg.net_width}, "frame.sn");
            rgb = gpu::empty(g, {1, 3, cfg.net_height, cfg.net_width}, "frame.rgb");
            sn_table = gpu::resize_table(g, cfg.width, cfg.height, cfg.net_width, cfg.net_height, "frame.sn_table");
        }
    }

    bool project_prepares_rgb = false;  // what project_seq was recorded for

    // LiDAR input: "project" also prepares the rgb tensor, which needs no depth, so both run on
    // the device while the host triangulates (FramePipeline::run).
    // A recording that throws (a validation error, pipeline creation) leaves no sequence, so the
    // next run records again instead of replaying a half-recorded one.
    void record_project(const ImageU8* image) {
        project_seq.reset();
        auto seq = std::make_unique<vk::CommandSequence>(g.ctx, g.pipelines);
        auto& s = *seq;
        s.begin();
        gpu::point_projection(s, cfg.projection, points, keys, sparse);
        s.mark("project");
        if (image) {
            gpu::prepare_rgb(s, rgb_src, rgb);
            s.mark("prepare_rgb");
        }
        s.end();
        project_seq = std::move(seq);
        project_prepares_rgb = image != nullptr;
        ++recordings;
    }

    // "frame": rasterize (LiDAR input) -> SNE -> normals resize, and for a dense-depth input the
    // rgb preparation.
    void record_frame(bool lidar, const ImageU8* image) {
        frame_seq.reset();
        auto seq = std::make_unique<vk::CommandSequence>(g.ctx, g.pipelines);
        auto& s = *seq;
        s.begin();
        if (lidar) {
            gpu::depth_rasterize(s, tris, owner, dense);
            s.mark("rasterize");
        }
        if (cfg.compute_normals) {
            gpu::sne_normals(s, dense, cfg.intrinsics, cfg.shift_cy_by_8, normals, cfg.sne);
            s.mark("sne");
        }
        if (cfg.compute_normals && cfg.net_width > 0) {
            gpu::resize_normals(s, normals, 3, sn_table, sn);
            s.mark("resize_sn");
            if (image && !lidar) {
                gpu::prepare_rgb(s, rgb_src, rgb);
                s.mark("prepare_rgb");
            }
        }
        s.end();
        frame_seq = std::move(seq);
        frame_lidar = lidar;
        frame_prepares_rgb = image && !lidar;
        ++recordings;
    }
};

FramePipeline::FramePipeline(Engine& engine, const FrameConfig& config)
    : impl_(std::make_unique<Impl>(engine, config)) {}
FramePipeline::~FramePipeline() = default;
const FrameConfig& FramePipeline::config() const { return impl_->cfg; }
int FramePipeline::recordings() const { return impl_->recordings; }

FrameResults FramePipeline::run(const FrameInputs& in, bool intermediates) {
    Impl& m = *impl_;
    const FrameConfig& c = m.cfg;
    check_inputs(c, in);
    FrameResults r;
    // A previous run that threw while "project" was in flight (e.g. in the triangulation) left
    // it running: finish it before any of its buffers is written or replaced.
    if (m.project_seq && m.project_seq->in_flight()) m.project_seq->wait();
    const bool lidar = in.lidar != nullptr;
    const bool want_rgb = in.rgb && c.net_width > 0 && c.compute_normals;
    if (want_rgb) {
        if (!m.rgb_src.bytes || m.rgb_src.in_w != in.rgb->width || m.rgb_src.in_h != in.rgb->height) {
            // Both sequences may refer to the old rgb source: neither may replay (and both go
            // with it before the new one is allocated, as the points below).
            m.project_seq.reset();
            m.frame_seq.reset();
            m.rgb_src = gpu::RgbSource{};
            m.rgb_src =
                gpu::rgb_source(m.g, in.rgb->width, in.rgb->height, c.net_width, c.net_height, false, "frame.rgb_src");
        }
        gpu::upload_rgb(in.rgb->data.data(), in.rgb->data.size(), m.rgb_src);
    }
    const ImageU8* rgb_image = want_rgb ? in.rgb : nullptr;
    bool rerecord_frame = !m.frame_seq || m.frame_lidar != lidar || (!lidar && want_rgb != m.frame_prepares_rgb);
    if (lidar) {
        require(c.projection.width == c.width, "FramePipeline: a LiDAR input needs FrameConfig::projection");
        if (!m.points.buffer || in.lidar->size() > m.points.capacity) {
            // The old buffer and "project", which refers to it, go before the larger one is
            // allocated: less device memory at the peak; after a failed allocation the next
            // frame allocates and records again.
            m.project_seq.reset();
            m.points = gpu::PointBuffer{};
            m.points =
                gpu::point_buffer(m.g, static_cast<uint32_t>(std::max<size_t>(in.lidar->size(), 1) * 5 / 4 + 1024),
                                  "frame.points");
        }
        if (!m.project_seq || want_rgb != m.project_prepares_rgb) m.record_project(rgb_image);
        gpu::upload_points(*in.lidar, m.points);
        // The device projects the points and prepares rgb while the host triangulates.
        m.project_seq->submit();
        const auto t0 = Clock::now();
        // The triangulation needs the points in scan order with duplicates (what SciPy gives Qhull;
        // the sparse image has lost both), so the host projects them once more (the CPU reference,
        // whose sparse image the GPU's equals bit for bit: tests/test_sensor_gpu.cpp).
        const Triangulation tri = delaunay_triangulate(project_points(*in.lidar, c.projection), c.width, c.height);
        const double triangulate_ms = ms_since(t0);
        m.project_seq->wait();
        for (auto& [label, ms] : m.project_seq->stage_times_ms()) r.stage_times.push_back({label, ms});
        for (auto& [label, v] : m.project_seq->stage_variants()) r.stage_variants[label] = v;
        if (!m.tris.buffer || tri.triangles.size() > m.tris.capacity) {
            m.frame_seq.reset();  // refers to the old buffer (as "project" above)
            m.tris = gpu::TriangleBuffer{};
            m.tris =
                gpu::triangle_buffer(m.g,
                                     static_cast<uint32_t>(std::max<size_t>(tri.triangles.size(), 1) * 5 / 4 + 1024),
                                     "frame.triangles");
            rerecord_frame = true;
        }
        gpu::upload_triangles(tri, m.tris);
        r.stage_times.push_back({"triangulate (host)", triangulate_ms});
        if (intermediates) r.sparse = gpu::download(m.sparse);
    } else {
        gpu::upload_into(*in.dense_depth, m.dense);
    }
    if (rerecord_frame) m.record_frame(lidar, rgb_image);
    m.frame_seq->submit_and_wait();
    for (auto& [label, ms] : m.frame_seq->stage_times_ms()) r.stage_times.push_back({label, ms});
    for (auto& [label, v] : m.frame_seq->stage_variants()) r.stage_variants[label] = v;
    if (intermediates) {
        r.dense = gpu::download(m.dense);
        if (c.compute_normals) r.normals = gpu::download(m.normals);
    }
    if (c.net_width > 0 && c.compute_normals) {
        r.sn = gpu::download(m.sn);
        if (want_rgb) r.rgb = gpu::download(m.rgb);
    }
    return r;
}

// ------------------------------------------------------------------------------------ CPU

CpuFramePipeline::CpuFramePipeline(const FrameConfig& config) : config_(config) { check_frame_config(config_); }

FrameResults CpuFramePipeline::run(const FrameInputs& in, bool intermediates) const {
    const FrameConfig& c = config_;
    check_inputs(c, in);
    FrameResults r;
    auto t0 = Clock::now();
    Tensor dense;
    if (in.lidar) {
        require(c.projection.width == c.width, "CpuFramePipeline: a LiDAR input needs FrameConfig::projection");
        const ProjectedPoints pts = project_points(*in.lidar, c.projection);
        r.sparse = sparse_depth(pts, c.width, c.height);
        r.stage_times.push_back({"project", ms_since(t0)});
        t0 = Clock::now();
        const Triangulation tri = delaunay_triangulate(pts, c.width, c.height);
        r.stage_times.push_back({"triangulate", ms_since(t0)});
        t0 = Clock::now();
        dense = rasterize_triangulation(tri, c.width, c.height);
        r.stage_times.push_back({"rasterize", ms_since(t0)});
    } else {
        dense = *in.dense_depth;
    }
    if (!c.compute_normals) {
        if (intermediates)
            r.dense = std::move(dense);
        else
            r.sparse = Tensor();
        return r;
    }
    t0 = Clock::now();
    Tensor normals = sne_normals_ref(dense, c.intrinsics, c.shift_cy_by_8, c.sne);
    r.stage_times.push_back({"sne", ms_since(t0)});
    if (c.net_width > 0) {
        t0 = Clock::now();
        r.sn = resize_normals(normals, c.net_width, c.net_height);
        r.stage_times.push_back({"resize_sn", ms_since(t0)});
        if (in.rgb) {
            t0 = Clock::now();
            r.rgb = prepare_rgb(*in.rgb, c.net_width, c.net_height);
            r.stage_times.push_back({"prepare_rgb", ms_since(t0)});
        }
    }
    if (intermediates) {
        r.dense = std::move(dense);
        r.normals = std::move(normals);
    } else {
        r.sparse = Tensor();
    }
    return r;
}

}  // namespace offnet
