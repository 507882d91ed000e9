#include "cli.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstring>

#include "offnet/error.hpp"
#include "offnet/frame_pipeline.hpp"

namespace offnet::cli {
namespace {
Verbosity g_verbosity = Verbosity::Normal;
}  // namespace

Verbosity verbosity() { return g_verbosity; }

void set_verbosity(const Args& args) {
    if (args.has("quiet") && args.has("verbose")) throw UsageError("--quiet and --verbose exclude each other");
    g_verbosity = args.has("quiet") ? Verbosity::Quiet : args.has("verbose") ? Verbosity::Verbose : Verbosity::Normal;
}

void note(const char* format, ...) {
    if (g_verbosity == Verbosity::Quiet) return;
    va_list ap;
    va_start(ap, format);
    std::vfprintf(stderr, format, ap);
    va_end(ap);
}

void detail(const char* format, ...) {
    if (g_verbosity != Verbosity::Verbose) return;
    va_list ap;
    va_start(ap, format);
    std::vfprintf(stderr, format, ap);
    va_end(ap);
}

namespace {

// Optimal string alignment distance: insertions, deletions, substitutions and swaps of two
// neighbours (the usual typo, "wieghts") each cost 1.
size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::vector<size_t>> d(a.size() + 1, std::vector<size_t>(b.size() + 1));
    for (size_t i = 0; i <= a.size(); ++i) d[i][0] = i;
    for (size_t j = 0; j <= b.size(); ++j) d[0][j] = j;
    for (size_t i = 1; i <= a.size(); ++i)
        for (size_t j = 1; j <= b.size(); ++j) {
            d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + (a[i - 1] != b[j - 1])});
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
                d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
        }
    return d[a.size()][b.size()];
}

std::vector<std::string> flag_names(const std::vector<FlagSpec>& specs) {
    std::vector<std::string> names;
    names.reserve(specs.size());
    for (const auto& s : specs) names.emplace_back(s.name);
    return names;
}

std::string did_you_mean(const std::string& suggestion) {
    return suggestion.empty() ? "" : " (did you mean " + suggestion + "?)";
}

// Why a plain argument is not taken, with the likeliest intent: a flag written without its
// dashes, or a value given to a switch.
std::string stray_argument_message(const std::string& word, const std::string& previous,
                                   const std::vector<FlagSpec>& specs, const std::string& command, int max_positional) {
    std::string m = "unexpected argument '" + word + "'";
    const std::string flag = closest_name(word, flag_names(specs));
    if (!flag.empty()) return m + did_you_mean("--" + flag);
    for (const auto& s : specs)
        if (previous == std::string("--") + s.name && !s.value)
            return m + " (--" + s.name + " is a switch and takes no value)";
    if (max_positional == 0) return m + " ('" + command + "' takes no plain arguments)";
    return m + " ('" + command + "' takes " + std::to_string(max_positional) + " plain arguments)";
}

}  // namespace

std::string closest_name(const std::string& word, const std::vector<std::string>& candidates) {
    std::string best;
    size_t best_distance = word.size() <= 4 ? 1 : 2;
    for (const auto& c : candidates) {
        const size_t d = edit_distance(word, c);
        if (d <= best_distance && (best.empty() || d < best_distance)) {
            best = c;
            best_distance = d;
        }
    }
    return best;
}

Args::Args(const std::string& command, int argc, char** argv, const std::vector<FlagSpec>& specs, int max_positional) {
    for (int i = 0; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            help_ = true;
            continue;
        }
        // The two short forms every subcommand takes; any other "-x" is a typo, not a file name.
        if (a == "-q") a = "--quiet";
        if (a == "-v") a = "--verbose";
        if (a.size() > 1 && a[0] == '-' && a[1] != '-') {
            const std::string near = closest_name(a.substr(1), flag_names(specs));
            throw UsageError("unknown flag " + a + " for '" + command + "' (the short flags are -h, -q and -v)" +
                             did_you_mean(near.empty() ? "" : "--" + near));
        }
        if (a.rfind("--", 0) != 0) {
            if (max_positional != kAnyNumber && positional_.size() >= static_cast<size_t>(max_positional))
                throw UsageError(stray_argument_message(a, i > 0 ? argv[i - 1] : "", specs, command, max_positional));
            positional_.push_back(a);
            continue;
        }
        std::string name = a.substr(2), value;
        auto eq = name.find('=');
        bool inline_value = eq != std::string::npos;
        if (inline_value) {
            value = name.substr(eq + 1);
            name = name.substr(0, eq);
        }
        const FlagSpec* spec = nullptr;
        for (const auto& s : specs)
            if (name == s.name) spec = &s;
        if (!spec) {
            const std::string near = closest_name(name, flag_names(specs));
            throw UsageError("unknown flag --" + name + " for '" + command + "'" +
                             did_you_mean(near.empty() ? "" : "--" + near));
        }
        if (spec->value) {
            if (!inline_value) {
                if (i + 1 >= argc) throw UsageError("flag --" + name + " needs a value (" + spec->value + ")");
                value = argv[++i];
            }
        } else if (inline_value) {
            throw UsageError("flag --" + name + " takes no value");
        } else {
            value = "1";
        }
        values_[name] = value;  // given twice: the last wins, so a wrapper's defaults can be overridden
    }
    if (!help_)
        for (const auto& s : specs)
            if (s.required && !values_.count(s.name))
                throw UsageError(std::string("missing required flag --") + s.name);
}

std::string Args::get(const std::string& flag, const std::string& fallback) const {
    auto it = values_.find(flag);
    return it == values_.end() ? fallback : it->second;
}

int Args::get_int(const std::string& flag, int fallback) const {
    if (!has(flag)) return fallback;
    try {
        size_t pos;
        int v = std::stoi(get(flag), &pos);
        if (pos != get(flag).size()) throw std::invalid_argument("trailing");
        return v;
    } catch (const std::exception&) {
        throw UsageError("flag --" + flag + " expects an integer, got '" + get(flag) + "'");
    }
}

int Args::get_int(const std::string& flag, int fallback, int lo, int hi) const {
    const int v = get_int(flag, fallback);
    if (v < lo || v > hi)
        throw UsageError("flag --" + flag + " " + get(flag) + ": expected " + std::to_string(lo) + ".." +
                         std::to_string(hi));
    return v;
}

double Args::get_double(const std::string& flag, double fallback) const {
    if (!has(flag)) return fallback;
    try {
        size_t pos;
        double v = std::stod(get(flag), &pos);
        if (pos != get(flag).size() || !std::isfinite(v)) throw std::invalid_argument("trailing or not finite");
        return v;
    } catch (const std::exception&) {
        throw UsageError("flag --" + flag + " expects a finite number, got '" + get(flag) + "'");
    }
}

bool Args::get_size(const std::string& flag, int& w, int& h) const {
    if (!has(flag)) return false;
    std::string v = get(flag);
    auto x = v.find('x');
    try {
        if (x == std::string::npos) throw std::invalid_argument("no x");
        size_t p1, p2;
        w = std::stoi(v.substr(0, x), &p1);
        h = std::stoi(v.substr(x + 1), &p2);
        if (p1 != x || p2 != v.size() - x - 1 || w <= 0 || h <= 0) throw std::invalid_argument("bad");
    } catch (const std::exception&) {
        throw UsageError("flag --" + flag + " expects WIDTHxHEIGHT (e.g. 1280x704), got '" + v + "'");
    }
    try {
        require_image_size(w, h, "flag --" + flag);
    } catch (const InvalidArgument& e) {
        throw UsageError(e.what());  // a bad flag: exit 2
    }
    return true;
}

const Command* find_command(const std::string& name) {
    for (const auto& c : commands())
        if (name == c.name) return &c;
    return nullptr;
}

void print_main_help(FILE* out) {
    std::fprintf(out,
                 "offnet - off-road freespace detection (OFF-Net, SNE-RoadSeg, FuseNet) on any Vulkan device (GPU or "
                 "lavapipe)\n\n"
                 "usage: offnet <subcommand> [flags]   (offnet <subcommand> --help for its flags)\n\nsubcommands:\n");
    for (const auto& c : commands()) std::fprintf(out, "  %-15s %s\n", c.name, c.summary);
    std::fprintf(out,
                 "\nenvironment: OFFNET_VALIDATE=1 turns on the Vulkan validation layers (errors on any message).\n");
}

void print_command_help(const Command& cmd, FILE* out) {
    std::fprintf(out, "usage: offnet %s %s\n\n%s\n", cmd.name, cmd.usage, cmd.description);
    if (!cmd.flags.empty()) std::fprintf(out, "\nflags:\n");
    for (const auto& f : cmd.flags) {
        std::string left = std::string("--") + f.name + (f.value ? std::string(" ") + f.value : "");
        // A flag with a long list of values takes its own line; its help goes under it.
        if (left.size() > 26)
            std::fprintf(out, "  %s\n  %-26s %s%s\n", left.c_str(), "", f.help, f.required ? " (required)" : "");
        else
            std::fprintf(out, "  %-26s %s%s\n", left.c_str(), f.help, f.required ? " (required)" : "");
    }
}

}  // namespace offnet::cli
