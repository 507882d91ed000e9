#include "cli.hpp"

#include <cmath>
#include <cstdarg>
#include <cstring>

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

Args::Args(const std::string& command, int argc, char** argv, const std::vector<FlagSpec>& specs) {
    for (int i = 0; i < argc; ++i) {
        std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            help_ = true;
            continue;
        }
        if (a.rfind("--", 0) != 0) {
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
        if (!spec) throw UsageError("unknown flag --" + name + " for '" + command + "'");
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
        values_[name] = value;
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
    // 2^26 pixels (8192x8192): far past any camera; a larger size would only fail later, deep in
    // an allocation, after minutes.
    if (int64_t(w) * h > (int64_t(1) << 26) || w > 16384 || h > 16384)
        throw UsageError("flag --" + flag + " " + v + ": at most 8192x8192 pixels (67108864) and 16384 on a side");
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
    for (const auto& c : commands()) std::fprintf(out, "  %-10s %s\n", c.name, c.summary);
    std::fprintf(out,
                 "\nenvironment: OFFNET_VALIDATE=1 turns on the Vulkan validation layers (errors on any message).\n");
}

void print_command_help(const Command& cmd, FILE* out) {
    std::fprintf(out, "usage: offnet %s %s\n\n%s\n", cmd.name, cmd.usage, cmd.description);
    if (!cmd.flags.empty()) std::fprintf(out, "\nflags:\n");
    for (const auto& f : cmd.flags) {
        std::string left = std::string("--") + f.name + (f.value ? std::string(" ") + f.value : "");
        std::fprintf(out, "  %-26s %s%s\n", left.c_str(), f.help, f.required ? " (required)" : "");
    }
}

}  // namespace offnet::cli
