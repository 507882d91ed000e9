#include "model/blocks/cnn_checkpoint.hpp"

#include <cmath>
#include <map>
#include <random>

#include "core/text.hpp"
#include "offnet/error.hpp"

namespace offnet::blocks {
void validate_cnn_entries(const StateDict& state, const EntryList& expected_list, const std::string& model) {
    std::vector<std::string> problems;
    std::map<std::string, std::vector<int64_t>> expected;
    for (const auto& [name, shape] : expected_list) {
        expected.emplace(name, shape);
        if (ends_with(name, "num_batches_tracked")) continue;  // unused; may be absent
        auto t = state.tensors.find(name);
        if (t == state.tensors.end())
            problems.push_back(state.int64s.count(name)
                                   ? "entry '" + name + "' is int64, expected float32"
                                   : "missing entry '" + name + "' (expected shape " + shape_to_string(shape) + ")");
        else if (t->second.shape != shape)
            problems.push_back("entry '" + name + "' has shape " + t->second.shape_str() + ", expected " +
                               shape_to_string(shape));
    }
    for (const auto& [name, t] : state.tensors)
        if (!expected.count(name)) problems.push_back("unexpected entry '" + name + "' (shape " + t.shape_str() + ")");
    for (const auto& kv : state.int64s)
        if (!expected.count(kv.first)) problems.push_back("unexpected entry '" + kv.first + "'");
    if (problems.empty()) return;
    std::string msg = "checkpoint does not match " + model + " (" + std::to_string(problems.size()) + " problem" +
                      (problems.size() > 1 ? "s" : "") + "): ";
    const size_t shown = std::min<size_t>(problems.size(), 10);
    for (size_t i = 0; i < shown; ++i) msg += (i ? "; " : "") + problems[i];
    if (shown < problems.size()) msg += "; and " + std::to_string(problems.size() - shown) + " more";
    throw Error(msg);
}

StateDict random_cnn_state(const EntryList& expected, uint32_t seed, double conv_gain,
                           const std::string& small_gamma_suffix) {
    StateDict st;
    std::mt19937 rng(seed);
    auto fill = [&](Tensor& t, float lo, float hi) {
        std::uniform_real_distribution<float> d(lo, hi);
        for (auto& v : t.data) v = d(rng);
    };
    for (const auto& [name, shape] : expected) {
        if (ends_with(name, "num_batches_tracked")) {
            st.int64s[name] = {100};
            st.int64_shapes[name] = shape;
            continue;
        }
        Tensor t(shape);
        if (ends_with(name, "running_var")) {
            fill(t, 0.8f, 1.25f);
        } else if (shape.size() == 1 && ends_with(name, ".weight") && !ends_with(name, "running_mean")) {
            const bool small = !small_gamma_suffix.empty() && ends_with(name, small_gamma_suffix);  // "": none
            fill(t, small ? 0.1f : 0.5f, small ? 0.3f : 1.5f);
        } else if (shape.size() == 1 || ends_with(name, "running_mean")) {  // biases, BN means
            fill(t, -0.1f, 0.1f);
        } else {
            const double fan_in = double(shape[1]) * shape[2] * shape[3];
            const float bound = static_cast<float>(std::sqrt(conv_gain / fan_in));
            fill(t, -bound, bound);
        }
        st.tensors[name] = std::move(t);
    }
    return st;
}

}  // namespace offnet::blocks
