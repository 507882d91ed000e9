#include "model/graph/node_list.hpp"

#include "offnet/error.hpp"

namespace offnet::graph {

TensorId NodeList::add_tensor(TensorSpec spec) {
    require(spec.in_place_of == kNoTensor || spec.in_place_of < static_cast<TensorId>(tensors_.size()),
            "node list: tensor '" + spec.name + "' is in place of a tensor not in the list");
    tensors_.push_back(std::move(spec));
    return static_cast<TensorId>(tensors_.size()) - 1;
}

TensorId NodeList::add_in_place(const std::string& name, std::vector<int64_t> shape, TensorId over) {
    TensorSpec spec{name, std::move(shape), tensor(over).storage};
    spec.in_place_of = over;
    require(spec.elements() <= tensor(over).elements(),
            "node list: tensor '" + name + "' is larger than '" + tensor(over).name + "', which it overwrites");
    return add_tensor(std::move(spec));
}

TensorId NodeList::add_slice(const std::string& name, TensorId of, int offset, int channels) {
    const TensorSpec& map = tensor(of);
    require(map.slice_of == kNoTensor && map.shape.size() == 2 && offset >= 0 && offset + channels <= map.shape[1],
            "node list: slice '" + name + "' is not within the channels of token map '" + map.name + "'");
    TensorSpec spec{name, {map.shape[0], channels}, map.storage};
    spec.slice_of = of;
    spec.channel_offset = offset;
    return add_tensor(std::move(spec));
}

TensorId NodeList::owner(TensorId id) const {
    while (tensor(id).slice_of != kNoTensor) id = tensor(id).slice_of;
    return id;
}

int64_t TensorSpec::elements() const { return shape_numel(shape); }
double TensorSpec::bytes() const { return double(elements()) * gpu::element_bytes(storage); }

double NodeBindings::bytes(TensorId id) const { return list.tensor(id).bytes(); }

void NodeBindings::require_whole(TensorId id, const std::string& node, const char* operand) const {
    require(list.tensor(id).slice_of == kNoTensor, "node list: '" + node + "' binds its " + operand + " '" +
                                                       list.tensor(id).name + "' whole, and it is a slice");
}

gpu::ConvViews NodeBindings::views(TensorId in, TensorId out) const {
    gpu::ConvViews v;
    const TensorSpec &x = list.tensor(in), &y = list.tensor(out);
    if (x.slice_of != kNoTensor) {
        v.in_stride = static_cast<int>(list.tensor(x.slice_of).shape[1]);
        v.in_offset = x.channel_offset;
    }
    if (y.slice_of != kNoTensor) {
        v.out_stride = static_cast<int>(list.tensor(y.slice_of).shape[1]);
        v.out_offset = y.channel_offset;
    }
    return v;
}

}  // namespace offnet::graph
