#include "model/fusenet/fusenet_nodes.hpp"

#include "model/fusenet/fusenet_arch.hpp"
#include "model/graph/conv_node.hpp"
#include "model/graph/maxpool_indices_node.hpp"
#include "model/graph/maxpool_node.hpp"
#include "model/graph/tokens_node.hpp"

namespace offnet::fusenet {
namespace {

using graph::kNoTensor;
using graph::NodeList;
using graph::TensorId;

constexpr int kChannels[6] = {0, 64, 128, 256, 512, 512};  // each level's maps

TensorId token_map(NodeList& list, const std::string& name, int64_t pixels, int channels,
                   graph::TensorRole role = graph::TensorRole::Intermediate) {
    return list.add_tensor({name, {pixels, blocks::round_up4(channels)}, gpu::Storage::F32, role});
}

// Where a block's first conv reads from, and how its last conv ends.
struct BlockIo {
    TensorId in = kNoTensor;
    TensorId unpool_offsets = kNoTensor;  // the decoder: the first conv reads `in` max-unpooled
    TensorId fuse_with = kNoTensor;       // the RGB encoder: the last conv's mean fusion, in place over it
    TensorId out = kNoTensor;             // the last conv's output; kNoTensor: a new map (or the fusion's)
    bool classifier_last = false;         // the last conv has neither BatchNorm nor ReLU
};

// A CBR block at h x w: its convs in order, the maps between them new tensors. Returns its output.
TensorId add_block(NodeList& list, const Block& b, const std::string& stage, int h, int w, const BlockIo& io) {
    const int64_t px = int64_t(h) * w;
    TensorId src = io.in;
    const bool decoder = io.unpool_offsets != kNoTensor;
    for (size_t i = 0; i < b.outs.size(); ++i) {
        const bool last = i + 1 == b.outs.size(), unpooled = decoder && i == 0;
        blocks::ConvLayerCheck layer;
        layer.conv = b.conv(i);
        layer.bn = io.classifier_last && last ? "" : b.bn(i);
        layer.relu = !(io.classifier_last && last);
        layer.use = conv_use(decoder, unpooled);
        layer.eps = kBatchNormEps;
        layer.in_h = unpooled ? h / 2 : h;
        layer.in_w = unpooled ? w / 2 : w;
        layer.conv_h = h;
        layer.conv_w = w;
        graph::ConvWiring wiring;
        wiring.in = src;
        wiring.offsets = unpooled ? io.unpool_offsets : kNoTensor;
        if (!last) {
            wiring.out = token_map(list, b.conv(i) + ".out", px, b.outs[i]);
        } else if (io.fuse_with != kNoTensor) {
            wiring.out = list.add_in_place(b.prefix + ".fused", {px, blocks::round_up4(b.outs[i])}, io.fuse_with);
            wiring.post_add = io.fuse_with;
            wiring.post_mean = true;
        } else {
            wiring.out = io.out != kNoTensor ? io.out : token_map(list, b.prefix + ".out", px, b.outs[i]);
        }
        list.add<graph::ConvNode>(stage, layer, wiring);
        src = wiring.out;
    }
    return src;
}

}  // namespace

NodeList node_list(int labels, int width, int height, NodeListIo* io) {
    NodeList list;
    const int H = height, W = width;
    const int64_t HW = int64_t(H) * W;
    NodeListIo ids;
    ids.rgb = list.add_tensor({"rgb", {1, 3, H, W}, gpu::Storage::F32, graph::TensorRole::Input});
    ids.depth = list.add_tensor({"depth", {1, 1, H, W}, gpu::Storage::F32, graph::TensorRole::Input});
    TensorId depth_in = token_map(list, "depth_tokens", HW, 4), rgb_in = token_map(list, "rgb_tokens", HW, 4);
    list.add<graph::TokensNode>("depth_tokens", "encoder.block1", 1, 4, ids.depth, depth_in);
    list.add<graph::TokensNode>("rgb_tokens", "encoder.block1", 3, 4, ids.rgb, rgb_in);
    TensorId offsets[6];
    for (int k = 1; k <= 5; ++k) {
        const std::string stage = "encoder.block" + std::to_string(k), level = std::to_string(k);
        const int h = H >> (k - 1), w = W >> (k - 1), c = kChannels[k];
        const int64_t pooled = int64_t(h / 2) * (w / 2);
        const TensorId depth_map = add_block(list, encoder_block("DEPTH", k), stage, h, w, {depth_in});
        // The depth map is pooled before the RGB block's fusion overwrites it with the mean; the
        // depth stream ends at level 5.
        if (k < 5) {
            const TensorId depth_pooled = token_map(list, "depth_pool" + level, pooled, c);
            list.add<graph::MaxPoolNode>("encoder.pool" + level + ".depth", stage, gpu::MaxPoolShape{c, h, w, 2, 2, 0},
                                         depth_map, depth_pooled);
            depth_in = depth_pooled;
        }
        BlockIo rgb_block{rgb_in};
        rgb_block.fuse_with = depth_map;
        const TensorId fused = add_block(list, encoder_block("RGB", k), stage, h, w, rgb_block);
        const TensorId rgb_pooled = token_map(list, "rgb_pool" + level, pooled, c);
        offsets[k] = list.add_tensor({"pool" + level + "_offsets", {pooled * c / 4}});
        list.add<graph::MaxPoolIndicesNode>("encoder.pool" + level, stage, c, h, w, fused, rgb_pooled, offsets[k]);
        rgb_in = rgb_pooled;
    }
    TensorId y = rgb_in;
    for (int k = 5; k >= 1; --k) {
        const int h = H >> (k - 1), w = W >> (k - 1);
        BlockIo dec{y};
        dec.unpool_offsets = offsets[k];
        if (k == 1) {
            ids.logits = token_map(list, "logits", HW, labels, graph::TensorRole::Output);
            dec.out = ids.logits;
            dec.classifier_last = true;
        }
        y = add_block(list, decoder_block(k, labels), "decoder.block" + std::to_string(k), h, w, dec);
    }
    list.winograd_width = W;
    list.winograd_channels = kChannels[5];
    if (io) *io = ids;
    return list;
}

}  // namespace offnet::fusenet
