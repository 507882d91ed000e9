// Files in and out, as every reader and writer of the engine uses them.
//
// Inputs: require_input_file() tells a missing file, a directory and an unreadable file apart
// before a parser sees it. Outputs: write_file_atomic() writes to a temporary name in the target's
// folder, checks every write and the close, and renames: a full disk, an I/O error or an interrupt
// never leaves a partial file under the final name. Interrupts: the CLI installs handlers for
// SIGINT/SIGTERM; the first one sets a flag that long loops poll (throw_if_interrupted), a second
// one, or the end of a grace period after the first, removes the temporaries being written and
// exits at once with 128 + the signal (a frame that outlasts the grace, or a read that blocks,
// cannot keep the process alive).
#pragma once
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "offnet/error.hpp"
#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// Throws Error "<what> <path>: no such file" / "is a directory" / "is not a regular file" /
// "cannot be read (permission?)". Returns the file's size in bytes.
uint64_t require_input_file(const std::string& path, const std::string& what);

// Checks before any work that `path` can be an output file: its folder exists and is one, and the
// path is not a folder. Throws InvalidArgument naming `what` (a flag, e.g. "--json").
void require_output_location(const std::string& path, const std::string& what);

// require_output_location, and the extension names an image format the engine writes (.png .jpg
// .jpeg .bmp .tif .tiff .pgm .ppm .pnm .webp) that holds 16-bit samples when `sixteen_bit` (.png
// .tif .tiff .pgm .ppm .pnm: a JPEG would saturate depth to 8 bits). Throws InvalidArgument.
void require_image_output(const std::string& path, const std::string& what, bool sixteen_bit);

// Writes `bytes` to `path` through `<dir>/.<name>.partial-<pid>` and a rename. Throws Error naming
// the file (and "disk full?" for ENOSPC/EDQUOT); on any failure the temporary is removed and
// `path` is left as it was. `what` names the output in messages ("logits .npy", "report JSON").
void write_file_atomic(const std::string& path, std::string_view bytes, const std::string& what);
// The same for a file made of several pieces written back to back (no copy into one buffer).
void write_file_atomic(const std::string& path, const std::vector<std::string_view>& pieces, const std::string& what);

// SIGINT / SIGTERM: see the header comment; `grace_seconds` (1..3600) after the first signal the
// process exits as at a second one. 20 s by default: inside Kubernetes' 30 s between SIGTERM and
// SIGKILL. Idempotent (the first call's grace holds).
constexpr unsigned kDefaultStopGraceSeconds = 20;
void install_interrupt_handlers(unsigned grace_seconds = kDefaultStopGraceSeconds);
// OFFNET_STOP_GRACE_S (whole seconds, 1..3600) or kDefaultStopGraceSeconds when unset or empty;
// InvalidArgument naming the variable for any other value.
unsigned stop_grace_from_environment();

// For a host program that keeps handlers of its own (the Python module): while a scope is alive,
// SIGINT and SIGTERM go to the engine's handlers as in the CLI (the first sets the flag that
// long loops poll, a second or the end of the grace exits with 128 + the signal, even inside a
// blocking call). The flag is cleared when the first of nested or concurrent scopes opens; when
// the last one closes, the program's own handlers come back and a signal that came is raised
// again for them to see, unless the scope ends by an exception (throw_if_interrupted's
// Interrupted already reports it). The grace is timed by a watchdog thread, not SIGALRM (the host
// may use it). Process-wide, like signal handlers; any thread.
class InterruptScope {
public:
    explicit InterruptScope(unsigned grace_seconds = kDefaultStopGraceSeconds);
    ~InterruptScope();
    InterruptScope(const InterruptScope&) = delete;
    InterruptScope& operator=(const InterruptScope&) = delete;

private:
    int exceptions_at_entry_;
};

// The signal received so far (SIGINT, SIGTERM) or 0.
int interrupt_signal();
// Throws Interrupted when a signal was received.
void throw_if_interrupted();

}  // namespace offnet
OFFNET_PUBLIC_END
