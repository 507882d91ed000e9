// One op's dispatches recorded into their own command buffer, submitted a few times, with the
// shader variants they used and their best device time: what a validate row reports beside its
// errors (the comparison itself is validation_row()).
#pragma once
#include <algorithm>
#include <string>

#include "host/gpu_tensor.hpp"
#include "model/net/validation_row.hpp"

namespace offnet {

struct TimedRun {
    std::string variants;  // CommandSequence::dispatched_variants_str()
    double ms = -1;        // fastest submission; -1 without timestamp support
};

template <class F>
TimedRun run_timed(gpu::Gpu& g, int repeats, F&& record) {
    vk::CommandSequence seq(g.ctx, g.pipelines);
    seq.begin();
    record(seq);
    seq.mark("op");
    seq.end();
    TimedRun t;
    for (int i = 0; i < std::max(1, repeats); ++i) {
        seq.submit_and_wait();
        const auto times = seq.stage_times_ms();
        if (!times.empty()) t.ms = t.ms < 0 ? times[0].second : std::min(t.ms, times[0].second);
    }
    t.variants = seq.dispatched_variants_str();
    return t;
}

// validation_row() with the run's variants and time.
inline ValidationRow timed_row(ValidationRow row, const TimedRun& run) {
    row.variant = run.variants;
    row.device_ms = run.ms;
    return row;
}

}  // namespace offnet
