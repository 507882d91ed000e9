// Small argument parser and the subcommand table of the offnet tool. Unknown flags (with a
// did-you-mean), stray arguments, missing values and missing required flags are UsageErrors
// (exit code 2). -h, -q and -v are --help, --quiet and --verbose; any other single-dash word is
// refused.
#pragma once
#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace offnet::cli {

class UsageError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

struct FlagSpec {
    const char* name;   // without the leading --
    const char* value;  // value placeholder, nullptr for a boolean switch
    const char* help;
    bool required = false;
};

class Args {
public:
    // At most max_positional plain arguments (kAnyNumber: no limit); one more is a UsageError.
    static constexpr int kAnyNumber = -1;
    Args(const std::string& command, int argc, char** argv, const std::vector<FlagSpec>& specs, int max_positional = 0);
    bool help() const { return help_; }
    bool has(const std::string& flag) const { return values_.count(flag) > 0; }
    std::string get(const std::string& flag, const std::string& fallback = "") const;
    int get_int(const std::string& flag, int fallback) const;
    // get_int, and a UsageError naming the flag unless lo <= value <= hi.
    int get_int(const std::string& flag, int fallback, int lo, int hi) const;
    double get_double(const std::string& flag, double fallback) const;
    // "WxH" -> (w, h)
    bool get_size(const std::string& flag, int& w, int& h) const;
    const std::vector<std::string>& positional() const { return positional_; }

private:
    std::map<std::string, std::string> values_;
    std::vector<std::string> positional_;
    bool help_ = false;
};

struct Command {
    const char* name;
    const char* summary;
    const char* usage;        // synopsis after "offnet NAME"
    const char* description;  // longer text for --help
    std::vector<FlagSpec> flags;
    int (*run)(const Args&);
    int max_positional = 0;  // plain arguments it takes (Args::kAnyNumber: any number)
};

// The candidate nearest to `word` by edit distance, if it is close enough to be a typo of it
// (at most 1 edit for words of up to 4 letters, 2 beyond); "" otherwise.
std::string closest_name(const std::string& word, const std::vector<std::string>& candidates);

const std::vector<Command>& commands();

// --quiet / --verbose, which every subcommand takes. Quiet: no progress and no notes on stderr
// (warnings such as a skipped frame, errors and the results on stdout stay). Verbose: also the
// device chosen and each frame's stage times, on stderr.
enum class Verbosity { Quiet, Normal, Verbose };
Verbosity verbosity();
void set_verbosity(const Args& args);  // UsageError for both flags at once
// printf to stderr unless --quiet (notes), or only with --verbose (details).
void note(const char* format, ...) __attribute__((format(printf, 1, 2)));
void detail(const char* format, ...) __attribute__((format(printf, 1, 2)));
const Command* find_command(const std::string& name);
void print_main_help(FILE* out);
void print_command_help(const Command& cmd, FILE* out);

// Command entry points (apps/cmd_<name>.cpp).
int run_devices(const Args&);
int run_net(const Args&);
int run_convert(const Args&);
int run_bench(const Args&);
int run_bench_ops(const Args&);  // offnet bench --ops
int run_infer(const Args&);
int run_eval(const Args&);
int run_merge(const Args&);
int run_demo(const Args&);
int run_validate(const Args&);
int run_depth(const Args&);
int run_normals(const Args&);
int run_random_weights(const Args&);

}  // namespace offnet::cli
