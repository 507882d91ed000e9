#include "model/sne_roadseg/roadseg_nodes.hpp"

#include "model/graph/conv_node.hpp"
#include "model/graph/maxpool_node.hpp"
#include "model/graph/tokens_node.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"

namespace offnet::roadseg {
namespace {

using graph::kNoTensor;
using graph::NodeList;
using graph::TensorId;

int level_stride(int level) {
    return level == 5 ? kLevelChannels[5] : kLevelChannels[level] * (kLevelNodes[level] + 1);
}

// Adds the nodes of RoadSeg's repeated parts (a conv layer, a ResNet stage) to a list.
class RoadSegListBuilder {
public:
    RoadSegListBuilder(NodeList& list, gpu::Storage storage) : list_(list), storage_(storage) {}

    TensorId add_map(const std::string& name, int64_t pixels, int channels) {
        return list_.add_tensor({name, {pixels, channels}, storage_});
    }

    // Conv `conv` (+ `bn`) of `in` (stored in_h x in_w) into `out`; the rest of the layer in `io`.
    void conv(const std::string& stage, const std::string& conv, const std::string& bn, int in_h, int in_w, int stride,
              int pad, graph::ConvWiring io, blocks::LayerInput input = blocks::LayerInput::Plain,
              bool winograd_allowed = true, bool relu = true) {
        blocks::ConvLayerCheck layer;
        layer.conv = conv;
        layer.bn = bn;
        layer.in_h = in_h;
        layer.in_w = in_w;
        layer.use.stride = stride;
        layer.use.pad = pad;
        layer.use.input = input;
        layer.use.winograd_allowed = winograd_allowed;
        layer.relu = relu;
        layer.eps = kBatchNormEps;
        list_.add<graph::ConvNode>(stage, layer, io, storage_);
    }

    // One ResNet stage of one encoder from `in` (in_h x in_w) to `out`; the last block's conv3
    // adds `post_add` after its ReLU (the fusion).
    void stage(const std::string& label, const std::string& encoder, int st, TensorId in, int in_h, int in_w,
               TensorId out, TensorId post_add) {
        const std::vector<Bottleneck> blocks = stage_blocks(encoder, st);
        TensorId cur = in;
        int h = in_h, w = in_w;
        for (size_t j = 0; j < blocks.size(); ++j) {
            const Bottleneck& b = blocks[j];
            const int oh = (h - 1) / b.stride + 1, ow = (w - 1) / b.stride + 1;
            const bool last = j + 1 == blocks.size();
            TensorId residual = cur;
            if (b.downsample) {
                residual = add_map(b.prefix + "shortcut", int64_t(oh) * ow, b.out());
                // The shortcut's conv + BatchNorm has no ReLU of its own.
                conv(label, b.prefix + "downsample.0", b.prefix + "downsample.1", h, w, b.stride, 0, {cur, residual},
                     blocks::LayerInput::Plain, true, false);
            }
            const TensorId t1 = add_map(b.prefix + "t1", int64_t(h) * w, b.planes);
            const TensorId t2 = add_map(b.prefix + "t2", int64_t(oh) * ow, b.planes);
            conv(label, b.prefix + "conv1", b.prefix + "bn1", h, w, 1, 0, {cur, t1});
            conv(label, b.prefix + "conv2", b.prefix + "bn2", h, w, b.stride, 1, {t1, t2}, blocks::LayerInput::Plain,
                 encoder_winograd_allowed(st));
            const TensorId dest = last ? out : add_map(b.prefix + "out", int64_t(oh) * ow, b.out());
            graph::ConvWiring io{t2, dest, residual};
            if (last) io.post_add = post_add;
            conv(label, b.prefix + "conv3", b.prefix + "bn3", oh, ow, 1, 0, io);
            cur = dest;
            h = oh;
            w = ow;
        }
    }

private:
    NodeList& list_;
    gpu::Storage storage_;
};

}  // namespace

NodeList node_list(int width, int height, int second_channels, gpu::Storage storage, NodeListIo* io) {
    NodeList list;
    RoadSegListBuilder b(list, storage);
    const int H = height, W = width;
    const int64_t HW = int64_t(H) * W;
    NodeListIo ids;
    // Inputs, their tokens and the logits stay float32 whatever the storage.
    const auto f32 = [&](const std::string& name, std::vector<int64_t> shape, graph::TensorRole role) {
        return list.add_tensor({name, std::move(shape), gpu::Storage::F32, role});
    };
    ids.rgb = f32("rgb", {1, 3, H, W}, graph::TensorRole::Input);
    ids.second = f32("second", {1, second_channels, H, W}, graph::TensorRole::Input);
    const TensorId tok_second = f32("second_tokens", {HW, 4}, graph::TensorRole::Intermediate);
    const TensorId tok_rgb = f32("rgb_tokens", {HW, 4}, graph::TensorRole::Intermediate);
    ids.logits = f32("logits", {HW, 4}, graph::TensorRole::Output);
    // Each level's concat, kept to the end (the decoder's nodes are the features).
    TensorId level[6];
    for (int L = 1; L <= 5; ++L) {
        level[L] = list.add_tensor({"level" + std::to_string(L),
                                    {int64_t(H >> L) * (W >> L), level_stride(L)},
                                    storage,
                                    graph::TensorRole::Output});
        const int nodes = L == 5 ? 0 : kLevelNodes[L];
        for (int j = 0; j <= nodes; ++j)
            ids.x[L][j] = list.add_slice("x" + std::to_string(L) + "_" + std::to_string(j), level[L],
                                         j * kLevelChannels[L], kLevelChannels[L]);
    }
    // Stems: the fused sum x1_0 = relu(bn(conv(rgb))) + A goes straight into level 1's slot 0.
    const int h1 = H / 2, w1 = W / 2, h2 = H / 4, w2 = W / 4;
    list.add<graph::TokensNode>("second_tokens", "stem", second_channels, 4, ids.second, tok_second);
    list.add<graph::TokensNode>("rgb_tokens", "stem", 3, 4, ids.rgb, tok_rgb);
    const TensorId a_stem = b.add_map("encoder_another_stem", int64_t(h1) * w1, 64);
    b.conv("stem", "encoder_another_conv1", "encoder_another_bn1", H, W, 2, 3, {tok_second, a_stem});
    graph::ConvWiring rgb_stem{tok_rgb, ids.x[1][0]};
    rgb_stem.post_add = a_stem;
    b.conv("stem", "encoder_rgb_conv1", "encoder_rgb_bn1", H, W, 2, 3, rgb_stem);
    const TensorId r_pool = b.add_map("encoder_rgb_pool", int64_t(h2) * w2, 64);
    const TensorId a_pool = b.add_map("encoder_another_pool", int64_t(h2) * w2, 64);
    list.add<graph::MaxPoolNode>("encoder_rgb_maxpool", "stem", gpu::MaxPoolShape{64, h1, w1, 3, 2, 1}, ids.x[1][0],
                                 r_pool);
    list.add<graph::MaxPoolNode>("encoder_another_maxpool", "stem", gpu::MaxPoolShape{64, h1, w1, 3, 2, 1}, a_stem,
                                 a_pool);
    // Encoders, stage by stage: the other stream's stage first, then the RGB stream's, whose last
    // conv adds it (the fusion) and writes x_{s+1}_0 into slot 0 of level s + 1.
    TensorId a_cur = a_pool, r_in = r_pool;
    for (int st = 1; st <= 4; ++st) {
        const std::string label = "encoder.layer" + std::to_string(st);
        const int in_h = H >> (st + (st == 1 ? 1 : 0)), in_w = W >> (st + (st == 1 ? 1 : 0));
        const int out_h = H >> (st + 1), out_w = W >> (st + 1);
        const TensorId a_next =
            b.add_map("encoder_another_layer" + std::to_string(st), int64_t(out_h) * out_w, 4 * kStagePlanes[st - 1]);
        b.stage(label, "encoder_another_", st, a_cur, in_h, in_w, a_next, kNoTensor);
        b.stage(label, "encoder_rgb_", st, r_in, in_h, in_w, ids.x[st + 1][0], a_next);
        r_in = ids.x[st + 1][0];
        a_cur = a_next;
    }
    // Decoder nodes in the published order.
    for (const DecoderNode& n : decoder_nodes()) {
        const std::string label = "decoder." + n.name();
        const int L = n.level, c = kLevelChannels[L], hl = H >> L, wl = W >> L;
        const TensorId src = ids.x[L + 1][n.index - 1], slot = ids.x[L][n.index];
        b.conv(label, n.up() + ".conv1", n.up() + ".bn1", H >> (L + 1), W >> (L + 1), 1, 1, {src, slot},
               blocks::LayerInput::Upsample2);
        const TensorId concat = list.add_slice(n.name() + ".concat", level[L], 0, (n.index + 1) * c);
        const TensorId mid = b.add_map(n.conv() + ".mid", int64_t(hl) * wl, c);
        b.conv(label, n.conv() + ".conv1", n.conv() + ".bn1", hl, wl, 1, 1, {concat, mid});
        b.conv(label, n.conv() + ".conv2", n.conv() + ".bn2", hl, wl, 1, 1, {mid, slot});
    }
    b.conv("final", "final.conv1", "final.bn1", h1, w1, 1, 1, {ids.x[1][4], ids.logits}, blocks::LayerInput::Upsample2);
    // A tile row of any level is at most that of a W-wide map of 512 channels: level L is W / 2^L
    // wide with at most (nodes + 1) kLevelChannels[L] <= 2^L 512 channels a conv.
    list.winograd_width = W;
    list.winograd_channels = 512;
    if (io) *io = ids;
    return list;
}

}  // namespace offnet::roadseg
