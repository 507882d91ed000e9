// Seeded random OFF-Net checkpoints (for `offnet validate` / `bench` without --weights, and tests).
// Same scales as scripts/torch_models/torch_offnet.py randomize_(): weights U(+-sqrt(3/fan_in)), biases
// U(-0.1, 0.1), norm weights U(0.8, 1.2), BN running_mean U(-0.2, 0.2), running_var U(0.5, 1.5),
// so activations stay O(1). (Values differ from PyTorch's generator; parity tests use the script.)
#include <cmath>
#include <random>

#include "core/text.hpp"
#include "offnet/network.hpp"

namespace offnet {

StateDict random_state_dict(const NetConfig& config, uint32_t seed) {
    StateDict st;
    std::mt19937 rng(seed);
    auto uniform = [&](Tensor& t, float lo, float hi) {
        std::uniform_real_distribution<float> d(lo, hi);
        for (auto& v : t.data) v = d(rng);
    };
    for (const auto& [name, shape] : expected_entries(config)) {
        if (is_int64_entry(name)) {
            st.int64s[name] = {1000};
            st.int64_shapes[name] = shape;
            continue;
        }
        Tensor t(shape);
        const bool is_norm = name.find("norm") != std::string::npos || name.find(".bn.") != std::string::npos;
        if (ends_with(name, "running_mean")) {
            uniform(t, -0.2f, 0.2f);
        } else if (ends_with(name, "running_var")) {
            uniform(t, 0.5f, 1.5f);
        } else if (is_norm && ends_with(name, ".weight")) {
            uniform(t, 0.8f, 1.2f);
        } else if (ends_with(name, ".bias") || shape.size() <= 1) {
            uniform(t, -0.1f, 0.1f);
        } else {
            int64_t fan_in = 1;
            for (size_t i = 1; i < shape.size(); ++i) fan_in *= shape[i];
            const float bound = static_cast<float>(std::sqrt(3.0 / double(fan_in)));
            uniform(t, -bound, bound);
        }
        st.tensors[name] = std::move(t);
    }
    return st;
}

}  // namespace offnet
