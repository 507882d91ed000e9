// run_sequence (offnet/freespace.hpp): the sequence mode of infer, eval, demo and Python's
// Freespace.run_many. One frame is read and prepared ahead, on a std::async worker.
#include <future>
#include <string>
#include <utility>
#include <vector>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/freespace.hpp"

namespace offnet {
namespace {

// Runs one step of a frame (its read, or its network and `done`): "" if it succeeded, else why the
// frame is skipped. What is not the frame's fault ends the sequence with its exception: a full
// disk, a lost device, an interrupt; with stop_at_first_error, any error.
template <class Step>
std::string skip_reason(const Step& step, const SequenceCallbacks& c) {
    try {
        step();
        return "";
    } catch (const WriteError&) {
        throw;
    } catch (const Interrupted&) {
        throw;
    } catch (const DeviceLost&) {
        throw;
    } catch (const Error& e) {
        if (c.stop_at_first_error) throw;
        return e.what();
    }
}

}  // namespace

void run_sequence(FreespaceRunner& runner, size_t count, const SequenceCallbacks& c) {
    require(bool(c.load) && bool(c.done) && bool(c.skipped), "run_sequence: load, done and skipped are required");
    auto start_load = [&](size_t i) {
        return std::async(std::launch::async, [&runner, &c, i] { return runner.prepare(c.load(i)); });
    };
    // The first available frame from `from`; the unavailable ones before it go to `gaps`, reported
    // after the frame before them, so that every callback comes in frame order.
    using Gaps = std::vector<std::pair<size_t, std::string>>;
    auto next_available = [&](size_t from, Gaps& gaps) {
        for (; from < count; ++from) {
            std::string why = c.unavailable ? c.unavailable(from) : std::string();
            if (why.empty()) break;
            gaps.emplace_back(from, std::move(why));
        }
        return from;
    };
    auto report = [&](Gaps& gaps) {
        for (const auto& [index, why] : gaps) c.skipped(index, why);
        gaps.clear();
    };
    Gaps gaps;
    size_t i = next_available(0, gaps);
    report(gaps);
    std::future<PreparedFrame> pending;
    if (i < count) pending = start_load(i);
    while (i < count) {
        // SIGINT/SIGTERM: stop between frames; `pending` waits for its read as it is destroyed.
        throw_if_interrupted();
        PreparedFrame frame;
        std::string why = skip_reason([&] { frame = pending.get(); }, c);
        const size_t next = next_available(i + 1, gaps);
        if (next < count) pending = start_load(next);  // overlaps with the network below
        if (why.empty())
            why = skip_reason(
                [&] {
                    FrameOutput out = runner.finish(std::move(frame));
                    c.done(i, out);
                },
                c);
        if (!why.empty()) c.skipped(i, why);
        report(gaps);
        i = next;
        throw_if_interrupted();
    }
}

}  // namespace offnet
