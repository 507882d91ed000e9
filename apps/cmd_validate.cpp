// offnet validate: device vs CPU reference, stage by stage and layer by layer.
#include <cstdio>

#include "app_common.hpp"
#include "offnet/digest.hpp"
#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/orfd_dataset.hpp"
#include "offnet/validation.hpp"
#include "report_json.hpp"

namespace offnet::cli {

int run_validate(const Args& args) {
    int w = 320, h = 192;
    args.get_size("size", w, h);
    StateDict state = load_weights(args, true);
    Engine engine(device_options(args));
    describe_device(engine.device());
    std::vector<ValidationRow> rows;
    const std::string data = args.get("data", repo_dir() + "/data/orfd-examples/y0613_1242");
    auto frames = list_orfd_frames(data, args.get("split", "testing"), kOrfdInferParts);
    require_complete(frames);
    for (auto& r : validate_frame(engine, frames[0].image, frames[0].dense_depth, frames[0].calib, 1280, 704))
        rows.push_back(r);
    for (auto& r : validate_network(engine, state, w, h)) rows.push_back(r);
    std::printf("offnet validate on %s (network rows at %dx%d, %s weights, frame %s)\n", engine.device().name.c_str(),
                w, h, args.has("weights") ? "checkpoint" : "seeded random", frames[0].timestamp.c_str());
    std::printf("  %-32s %11s %11s %11s  %s\n", "stage / layer", "max abs", "max rel", "NMSE", "verdict (tolerance)");
    int failed = 0;
    for (const auto& r : rows) {
        std::printf("  %-32s %11.3e %11.3e %11.3e  %s (abs %.0e + rel %.0e, nmse %.0e)\n", r.name.c_str(), r.max_abs,
                    r.max_rel, r.nmse, r.passed ? "ok  " : "FAIL", r.tol_abs, r.tol_rel, r.tol_nmse);
        failed += !r.passed;
    }
    if (args.has("json")) {
        Json report = report_base("offnet-validate/1");
        report["device"] = device_json(engine.device());
        report["weights"] = args.has("weights") ? Json(args.get("weights")) : Json(nullptr);
        report["weights_sha256"] = args.has("weights") ? Json(sha256_file(args.get("weights"))) : Json(nullptr);
        report["model"] = identify_model(state).architecture;
        report["network_size"] = Json::array({w, h});
        report["frame"] = frames[0].image;
        report["passed"] = failed == 0;
        report["rows"] = Json::array();
        for (const auto& r : rows)
            report["rows"].push_back({{"name", r.name},
                                      {"max_abs", r.max_abs},
                                      {"max_rel", r.max_rel},
                                      {"nmse", r.nmse},
                                      {"tolerance", r.tolerance.empty() ? Json(nullptr) : Json(r.tolerance)},
                                      {"tol_abs", r.tol_abs},
                                      {"tol_rel", r.tol_rel},
                                      {"tol_nmse", r.tol_nmse},
                                      {"violations", r.violations},
                                      {"passed", r.passed}});
        write_json_report(args.get("json"), report);
    }
    if (failed) {
        std::printf("validate: %d of %zu rows FAILED:", failed, rows.size());
        for (const auto& r : rows)
            if (!r.passed) std::printf(" %s", r.name.c_str());
        std::printf("\n");
        return 1;
    }
    std::printf("validate: all %zu rows within tolerance\n", rows.size());
    return 0;
}

}  // namespace offnet::cli
