// The per-layer conv forms of a CNN (blocks::choose_conv_form), as the tests read them: a run with
// KernelTuning::conv3x3 forcing a form ("" lets each layer choose) and profile on, so each conv is
// its own stage and DeviceModel::stage_variants() lists what it dispatched.
#pragma once
#include <map>
#include <sstream>
#include <string>

#include "offnet/device.hpp"
#include "offnet/model.hpp"

namespace offnet::test {

struct ConvFormRun {
    Tensor logits;
    std::map<std::string, std::string> variants;  // conv name -> its stage's variants, comma-separated
};

inline ConvFormRun run_with_conv_form(const StateDict& state, int width, int height, const Tensor& first,
                                      const Tensor& second, const std::string& form) {
    DeviceOptions o;
    o.tuning.conv3x3 = form;
    Engine engine(o);
    GpuNetworkOptions profile;
    profile.profile = true;
    auto model = load_device_model(engine, state, width, height, profile);
    ConvFormRun run{model->forward(first, second), {}};
    for (auto& [label, v] : model->stage_variants()) run.variants[label] = v;
    return run;
}

// Whether conv `conv` dispatched `variant` (or its _ssbo form); "x*" matches any variant that
// starts with x.
inline bool dispatched(const ConvFormRun& run, const std::string& conv, const std::string& variant) {
    auto it = run.variants.find(conv);
    if (it == run.variants.end()) return false;
    std::stringstream list(it->second);
    for (std::string name; std::getline(list >> std::ws, name, ',');) {
        if (variant.back() == '*' ? name.rfind(variant.substr(0, variant.size() - 1), 0) == 0
                                  : name == variant || name == variant + "_ssbo")
            return true;
    }
    return false;
}

// "conv: its variants", for a failure message.
inline std::string variants_of(const ConvFormRun& run, const std::string& conv) {
    auto it = run.variants.find(conv);
    return conv + ": " + (it == run.variants.end() ? std::string("(no such stage)") : it->second);
}

}  // namespace offnet::test
