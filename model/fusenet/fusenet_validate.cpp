// offnet validate for FuseNet: one row per conv layer (blocks::check_conv_layer: folded device
// conv, the decoder's first convs reading the unpooled input, against the literal CPU layer),
// float32 only (validate_network refuses fp16 storage for FuseNet). The whole network's row is
// validate_network's.
#include "model/blocks/conv_layer_check.hpp"
#include "model/fusenet/fusenet_arch.hpp"
#include "model/fusenet/fusenet_models.hpp"
#include "model/net/validation_row.hpp"
#include "offnet/error.hpp"

namespace offnet::fusenet {

std::vector<ValidationRow> validate_layers(Engine& engine, const StateDict& state, int width, int height,
                                           const ValidationOptions& options) {
    require(!options.fp16_storage, "validate: FuseNet has no fp16 storage");
    std::vector<ValidationRow> rows;
    uint32_t seed = 1;
    const int labels = labels_of(state);
    auto check = [&](const Block& b, int h, int w, bool unpool, bool classifier_last) {
        for (size_t i = 0; i < b.outs.size(); ++i) {
            blocks::ConvLayerCheck c;
            c.conv = b.conv(i);
            const bool classifier = classifier_last && i + 1 == b.outs.size();
            c.bn = classifier ? "" : b.bn(i);
            c.relu = !classifier;
            c.in_h = h;
            c.in_w = w;
            c.use = conv_use(unpool, unpool && i == 0);  // as the forward pass loads it (the decoder unpools)
            if (unpool && i == 0) {
                c.in_h = h / 2;
                c.in_w = w / 2;
                c.conv_h = h;
                c.conv_w = w;
            }
            c.eps = kBatchNormEps;
            rows.push_back(blocks::check_conv_layer(engine, state, c, seed, options.timing_repeats));
            seed += 3;
        }
    };
    for (const char* stream : {"RGB", "DEPTH"})
        for (int k = 1; k <= 5; ++k) check(encoder_block(stream, k), height >> (k - 1), width >> (k - 1), false, false);
    for (int k = 5; k >= 1; --k) check(decoder_block(k, labels), height >> (k - 1), width >> (k - 1), true, k == 1);
    return rows;
}

}  // namespace offnet::fusenet
