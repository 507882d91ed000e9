#include "model/blocks/device_conv.hpp"

#include "host/ops/gpu_ops.hpp"

namespace offnet::blocks {

DeviceConv upload_conv(gpu::Gpu& g, const FoldedConv& f, const std::string& name, gpu::Storage storage) {
    DeviceConv d;
    d.real_cout = static_cast<int>(f.weight.shape.at(0));
    d.real_cin = static_cast<int>(f.weight.shape.at(1));
    d.kernel = static_cast<int>(f.weight.shape.at(2));
    d.cout = round_up4(d.real_cout);
    d.cin = round_up4(d.real_cin);
    d.weight = gpu::upload(g, gpu::conv2d_gemm_weight_layout(pad_conv_channels(f.weight, d.cout, d.cin)),
                           name + ".weight", storage);
    d.bias = gpu::upload(g, pad_vector(f.bias, d.cout), name + ".bias", storage);
    return d;
}

}  // namespace offnet::blocks
