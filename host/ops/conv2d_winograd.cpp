// conv2d as Winograd F(m x m, 3x3), m = 2 or 4 (Lavin & Gray): 3x3, stride 1, padding 1, token
// layout in and out, groups 1, Cin and Cout multiples of 4. With n = m + 2, per chunk of tile rows:
// winograd_input writes the transformed tiles V [tiles, n^2, Cin], n^2 GEMMs (gemm_vec4, the
// linear path: position k's rows are V's k-th Cin texels of each tile, strided views) multiply
// them by the transformed weight U_k [Cin, Cout] into M [tiles, n^2, Cout], and winograd_output
// writes Y = A^T M A with the conv's epilogue. Multiplies per output and input channel: n^2 / m^2
// (4 for F(2x2), 2.25 for F(4x4)) against 9 for the direct conv. The two scratch buffers hold one
// chunk each. The input transform may also read the conv's input x2 upsampled or max-unpooled
// from the stored map (conv2d_winograd_upsample2 / _unpool2, the twins of conv2d_upsample2 / _unpool2).
#include <algorithm>
#include <numeric>

#include "host/ops/gemm_vec4_dispatch.hpp"
#include "host/ops/gpu_ops.hpp"
#include "params/linear.h"
#include "params/winograd.h"

namespace offnet::gpu {

bool conv2d_winograd_supported(const Conv2dShape& s) {
    return s.groups == 1 && s.cin % 4 == 0 && s.cout % 4 == 0 && s.input_hwc && s.output_hwc && !s.gelu &&
           s.kernel_h == 3 && s.kernel_w == 3 && s.stride_y == 1 && s.stride_x == 1 && s.pad_y == 1 && s.pad_x == 1;
}

namespace {

void require_out_tile(int m, const std::string& op) {
    require(m == 2 || m == 4,
            op + ": the output tile must be 2 (F(2x2, 3x3)) or 4 (F(4x4, 3x3)), got " + std::to_string(m));
}

int64_t tile_row_floats(const Conv2dShape& s, int m) {
    return int64_t((s.in_w + m - 1) / m) * (m + 2) * (m + 2) * std::max(s.cin, s.cout);
}

}  // namespace

std::vector<Tensor> conv2d_winograd_weight_layout(const Tensor& w, int m) {
    require_out_tile(m, "conv2d_winograd_weight_layout");
    require(w.rank() == 4 && w.shape[2] == 3 && w.shape[3] == 3,
            "conv2d_winograd_weight_layout: weight must be [Cout, Cin, 3, 3], got " + w.shape_str());
    // G for F(2x2, 3x3) and F(4x4, 3x3) (points 0, +-1, +-2, inf); U = G g G^T in double, rounded once.
    static constexpr double kG2[4][3] = {{1, 0, 0}, {0.5, 0.5, 0.5}, {0.5, -0.5, 0.5}, {0, 0, 1}};
    static constexpr double kG4[6][3] = {{1.0 / 4, 0, 0},
                                         {-1.0 / 6, -1.0 / 6, -1.0 / 6},
                                         {-1.0 / 6, 1.0 / 6, -1.0 / 6},
                                         {1.0 / 24, 1.0 / 12, 1.0 / 6},
                                         {1.0 / 24, -1.0 / 12, 1.0 / 6},
                                         {0, 0, 1}};
    const int n = m + 2;
    auto g_at = [&](int i, int j) { return m == 2 ? kG2[i][j] : kG4[i][j]; };
    const int64_t co = w.shape[0], ci = w.shape[1];
    std::vector<Tensor> u(size_t(n * n), Tensor({ci, co}));
    for (int64_t o = 0; o < co; ++o)
        for (int64_t c = 0; c < ci; ++c) {
            const float* g = &w.data[(o * ci + c) * 9];
            double gg[6][3] = {};  // G g
            for (int i = 0; i < n; ++i)
                for (int x = 0; x < 3; ++x)
                    for (int y = 0; y < 3; ++y) gg[i][x] += g_at(i, y) * g[y * 3 + x];
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    double v = 0;
                    for (int x = 0; x < 3; ++x) v += gg[i][x] * g_at(j, x);
                    u[size_t(i) * size_t(n) + size_t(j)].data[c * co + o] = static_cast<float>(v);
                }
        }
    return u;
}

std::vector<GpuTensor> upload_winograd_weight(Gpu& g, const Tensor& weight, int out_tile, const std::string& name) {
    std::vector<GpuTensor> u;
    for (const Tensor& uk : conv2d_winograd_weight_layout(weight, out_tile)) u.push_back(upload(g, uk, name));
    return u;
}

int64_t winograd_scratch_floats(const Conv2dShape& s, int m, int64_t budget_bytes) {
    require_out_tile(m, "winograd_scratch_floats");
    const int64_t tile_rows = (s.in_h + m - 1) / m, per_row = tile_row_floats(s, m);
    return std::min(tile_rows, std::max<int64_t>(1, budget_bytes / 4 / per_row)) * per_row;
}

namespace {

enum class InputTransform { None, Upsample2, Unpool2 };

// s: the conv as it sees its input (height and width of the transformed map, which are the
// output's); src_h x src_w: the stored input's size.
void dispatch_winograd(vk::CommandSequence& seq, const std::string& op, const Conv2dShape& s, int src_h, int src_w,
                       InputTransform transform, const GpuTensor& x, const GpuTensor* offsets,
                       const std::vector<GpuTensor>& u, const GpuTensor& bias, const GpuTensor& y,
                       const WinogradScratch& scratch, const ConvViews& v, const ConvEpilogue& e) {
    require(conv2d_winograd_supported(s), op + ": needs a 3x3 conv of stride 1 and padding 1, token layout in and "
                                               "out, groups 1, Cin and Cout % 4 == 0, no GELU");
    require(u.size() == 16 || u.size() == 36,
            op +
                ": the weight must be the 16 (F(2x2, 3x3)) or 36 (F(4x4, 3x3)) matrices of "
                "conv2d_winograd_weight_layout, got " +
                std::to_string(u.size()));
    const uint32_t m = u.size() == 16 ? 2 : 4, n2 = (m + 2) * (m + 2);
    for (const GpuTensor& uk : u)
        require(uk.shape == std::vector<int64_t>{s.cin, s.cout},
                op + ": each transformed weight must be [Cin, Cout] = [" + std::to_string(s.cin) + ", " +
                    std::to_string(s.cout) + "], got " + shape_to_string(uk.shape));
    const auto [in_stride, out_stride] = conv_view_strides(op, s, v);
    const int64_t pixels = int64_t(s.in_h) * s.in_w;
    require(x.numel() == int64_t(src_h) * src_w * in_stride,
            op + ": input " + shape_to_string(x.shape) + " does not hold " + std::to_string(src_h) + "x" +
                std::to_string(src_w) + " pixels of " + std::to_string(in_stride) + " channels");
    if (transform == InputTransform::Unpool2) {
        require(offsets && offsets->numel() == int64_t(src_h) * src_w * s.cin / 4,
                op + ": unpool offsets must hold one uint per pooled texel ([pooled H*W, Cin/4])");
        require((s.in_h == 2 * src_h || s.in_h == 2 * src_h + 1) && (s.in_w == 2 * src_w || s.in_w == 2 * src_w + 1),
                op + ": the unpooled size must be twice the pooled size (or one more: unpool5's output_size)");
    }
    require(y.numel() == pixels * out_stride, op + ": output " + shape_to_string(y.shape) + " does not hold " +
                                                  std::to_string(pixels) + " pixels of " + std::to_string(out_stride) +
                                                  " channels");
    require(bias.numel() == s.cout, op + ": bias must have Cout values");
    for (const GpuTensor* t : {e.residual, e.post_add})
        require(!t || t->numel() == pixels * s.cout, op + ": residual / post-add must be H*W x Cout, dense");
    require(!e.post_mean || e.post_add, op + ": a mean fusion needs the other stream (post_add)");
    require(scratch.input.buffer && scratch.products.buffer && !scratch.input.half() && !scratch.products.half(),
            op + ": needs its two float32 scratch buffers");

    const int64_t per_row = tile_row_floats(s, int(m));
    const int64_t capacity = std::min(scratch.input.numel(), scratch.products.numel());
    const uint32_t tiles_w = (s.in_w + m - 1) / m, tile_rows = (s.in_h + m - 1) / m;
    int64_t chunk_rows = std::min<int64_t>(tile_rows, capacity / per_row);
    require(chunk_rows >= 1, op + ": the scratch buffers hold " + std::to_string(capacity) +
                                 " floats, less than one tile row (" + std::to_string(per_row) +
                                 "): size them with winograd_scratch_floats");
    // Y is bound whole where it fits one storage binding, else per chunk from the last texel at or
    // before the chunk's first output that the device's offset alignment allows.
    const uint64_t texel_bytes = 4 * uint64_t(y.element_bytes());
    const uint64_t row_bytes = uint64_t(s.in_w) * out_stride * y.element_bytes();
    const auto& limits = seq.context().properties().limits;
    const bool bind_whole = uint64_t(pixels) * out_stride * y.element_bytes() <= limits.maxStorageBufferRange;
    const uint64_t align =
        std::lcm<uint64_t>(std::max<uint64_t>(1, limits.minStorageBufferOffsetAlignment), texel_bytes);
    if (!bind_whole) {
        const int64_t binding_rows = int64_t((limits.maxStorageBufferRange - align) / (m * row_bytes));
        chunk_rows = std::min(chunk_rows, binding_rows);
        require(chunk_rows >= 1, op + ": " + std::to_string(m) + " output rows of " + std::to_string(row_bytes) +
                                     " bytes exceed this device's maxStorageBufferRange");
    }

    const uint32_t flags = (e.relu ? LINEAR_RELU : 0u) | (e.post_mean ? LINEAR_POST_HALF : 0u) | LINEAR_HAS_BIAS |
                           (e.residual ? LINEAR_HAS_RESIDUAL : 0u) | (e.post_add ? LINEAR_POST_ADD : 0u);
    const std::string suffix = m == 4 ? "_f43" : "";
    const std::string input_variant = transform == InputTransform::Upsample2 ? "winograd_input_up2"
                                      : transform == InputTransform::Unpool2 ? "winograd_input_unpool2"
                                                                             : "winograd_input";
    std::vector<VkDescriptorType> input_types = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                                 VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
    if (transform == InputTransform::Unpool2) input_types.push_back(VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER);
    const vk::PipelineDesc input_desc{input_variant + suffix, input_types, sizeof(params::WinogradParams), {}};
    const vk::PipelineDesc output_desc =
        output_pipeline("winograd_output" + suffix, y,
                        {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                         VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                         VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                        sizeof(params::WinogradParams), {flags});
    const uint32_t cin4 = s.cin / 4, cout4 = s.cout / 4;
    for (uint32_t row0 = 0; row0 < tile_rows; row0 += uint32_t(chunk_rows)) {
        const uint32_t rows = std::min<uint32_t>(uint32_t(chunk_rows), tile_rows - row0);
        const int64_t tiles = int64_t(rows) * tiles_w;
        const GpuTensor input_tiles = view_as(scratch.input, {tiles * n2, s.cin});
        const GpuTensor products = view_as(scratch.products, {tiles * n2, s.cout});

        params::WinogradParams p{};
        p.height = s.in_h;
        p.width = s.in_w;
        p.tiles_w = tiles_w;
        p.tile_row0 = row0;
        p.tile_rows = rows;
        p.channels4 = cin4;
        p.stride4 = in_stride / 4;
        p.offset4 = v.in_offset / 4;
        p.src_h = src_h;
        p.src_w = src_w;
        // PyTorch's align_corners ratio, as it computes it: float32 (n - 1) / (2n - 1); 0 for n = 1.
        p.ratio_y = s.in_h > 1 ? float(src_h - 1) / float(s.in_h - 1) : 0.0f;
        p.ratio_x = s.in_w > 1 ? float(src_w - 1) / float(s.in_w - 1) : 0.0f;
        std::vector<vk::BufferRef> input_refs = {x.read(), input_tiles.write()};
        if (transform == InputTransform::Unpool2) {
            vk::BufferRef o = offsets->read();
            o.texel_format = VK_FORMAT_R32_UINT;  // one packed uint per pooled texel
            input_refs.push_back(o);
        }
        const Grid gi = grid_for(uint64_t(tiles) * cin4, 64);
        seq.dispatch(input_desc, input_refs, &p, gi.x, gi.y);

        for (uint32_t k = 0; k < n2; ++k) {
            params::GemmVec4Params g{};
            g.M = static_cast<uint32_t>(tiles);
            g.N = s.cout;
            g.K = s.cin;
            g.a_stride4 = n2 * cin4;
            g.a_offset4 = k * cin4;
            g.y_stride4 = n2 * cout4;
            g.y_offset4 = k * cout4;
            dispatch_gemm_vec4(seq, "gemm_vec4", g, {input_tiles, u[k], nullptr, nullptr, nullptr, products});
        }

        p.channels4 = cout4;
        p.stride4 = out_stride / 4;
        p.offset4 = v.out_offset / 4;
        p.flags = flags;
        const uint64_t first_byte = uint64_t(m) * row0 * row_bytes / align * align;
        const uint64_t end_byte = std::min<uint64_t>(s.in_h, uint64_t(m) * (row0 + rows)) * row_bytes;
        p.y_texel0 = bind_whole ? 0 : uint32_t(first_byte / texel_bytes);
        const vk::BufferRef y_ref =
            bind_whole ? y.write() : y.ref(vk::Access::Write, first_byte, end_byte - first_byte);
        const GpuTensor& residual = e.residual ? *e.residual : products;
        const GpuTensor& post = e.post_add ? *e.post_add : products;
        const Grid go = grid_for(uint64_t(tiles) * cout4, 64);
        seq.dispatch(output_desc, {products.read(), bias.read(), residual.read(), post.read(), y_ref}, &p, go.x, go.y);
    }
}

}  // namespace

void conv2d_winograd(vk::CommandSequence& seq, const Conv2dShape& s, const GpuTensor& x,
                     const std::vector<GpuTensor>& u, const GpuTensor& bias, const GpuTensor& y,
                     const WinogradScratch& scratch, const ConvViews& v, const ConvEpilogue& e) {
    dispatch_winograd(seq, "conv2d_winograd", s, s.in_h, s.in_w, InputTransform::None, x, nullptr, u, bias, y, scratch,
                      v, e);
}

void conv2d_winograd_upsample2(vk::CommandSequence& seq, const Conv2dShape& s, const GpuTensor& x,
                               const std::vector<GpuTensor>& u, const GpuTensor& bias, const GpuTensor& y,
                               const WinogradScratch& scratch, const ConvViews& v, const ConvEpilogue& e) {
    Conv2dShape seen = s;
    seen.in_h = 2 * s.in_h;
    seen.in_w = 2 * s.in_w;
    dispatch_winograd(seq, "conv2d_winograd_upsample2", seen, s.in_h, s.in_w, InputTransform::Upsample2, x, nullptr, u,
                      bias, y, scratch, v, e);
}

void conv2d_winograd_unpool2(vk::CommandSequence& seq, const Conv2dShape& s, int pooled_h, int pooled_w,
                             const GpuTensor& x, const GpuTensor& offsets, const std::vector<GpuTensor>& u,
                             const GpuTensor& bias, const GpuTensor& y, const WinogradScratch& scratch,
                             const ConvViews& v, const ConvEpilogue& e) {
    dispatch_winograd(seq, "conv2d_winograd_unpool2", s, pooled_h, pooled_w, InputTransform::Unpool2, x, &offsets, u,
                      bias, y, scratch, v, e);
}

}  // namespace offnet::gpu
