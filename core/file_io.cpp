#include "offnet/file_io.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <mutex>
#include <thread>

namespace offnet {

uint64_t require_input_file(const std::string& path, const std::string& what) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        const int e = errno;
        throw Error(what + " " + path + ": " +
                    (e == ENOENT || e == ENOTDIR ? std::string("no such file") : std::string(std::strerror(e))));
    }
    require(!S_ISDIR(st.st_mode), what + " " + path + ": is a directory, expected a file");
    require(S_ISREG(st.st_mode), what + " " + path + ": is not a regular file");
    require(::access(path.c_str(), R_OK) == 0, what + " " + path + ": cannot be read (permission?)");
    return static_cast<uint64_t>(st.st_size);
}

namespace {

// Temporaries being written, for the second-signal handler (which may only call async-signal-safe
// functions: it reads these fixed buffers and calls unlink). A few slots suffice: the engine
// writes one file at a time per thread.
constexpr int kTempSlots = 16;
constexpr size_t kTempPathMax = 4096;
char g_temp_paths[kTempSlots][kTempPathMax];
std::atomic<bool> g_temp_used[kTempSlots];
std::atomic<int> g_signal{0};

int claim_temp_slot(const std::string& temp) {
    if (temp.size() >= kTempPathMax) return -1;
    for (int i = 0; i < kTempSlots; ++i) {
        bool expected = false;
        if (g_temp_used[i].compare_exchange_strong(expected, true)) {
            std::memcpy(g_temp_paths[i], temp.c_str(), temp.size() + 1);
            return i;
        }
    }
    return -1;  // still safe: the temporary is removed on every normal path
}

void release_temp_slot(int slot) {
    if (slot >= 0) g_temp_used[slot].store(false);
}

std::atomic<unsigned> g_grace_seconds{kDefaultStopGraceSeconds};
std::atomic<bool> g_grace_by_alarm{false};

// Drops the half-written temporaries and leaves now (async-signal-safe calls only).
void leave_now(int sig) {
    for (int i = 0; i < kTempSlots; ++i)
        if (g_temp_used[i].load()) ::unlink(g_temp_paths[i]);
    ::_exit(128 + sig);
}

void say(const char* text) {  // write(2) is async-signal-safe; its result cannot be acted on here
    const ssize_t ignored = ::write(STDERR_FILENO, text, std::strlen(text));
    (void)ignored;
}

extern "C" void on_interrupt(int sig) {
    if (g_signal.exchange(sig) != 0) {  // a second signal: the user insists
        say("offnet: a second signal: exiting now (partial outputs removed)\n");
        leave_now(sig);
    }
    // The first: stop between frames, or at the grace's end (the CLI's SIGALRM; an InterruptScope's
    // watchdog thread instead, as the host program may use SIGALRM itself).
    if (g_grace_by_alarm.load()) ::alarm(g_grace_seconds.load());
}

extern "C" void on_grace_over(int) {
    say("offnet: the stop's grace period (OFFNET_STOP_GRACE_S) is over: exiting now (partial outputs removed)\n");
    leave_now(g_signal.load());
}

// Writes every piece; returns 0 or the errno of the first failure.
int write_all(int fd, const std::vector<std::string_view>& pieces) {
    for (std::string_view bytes : pieces) {
        size_t done = 0;
        while (done < bytes.size()) {
            const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) return n < 0 ? errno : EIO;
            done += static_cast<size_t>(n);
        }
    }
    return 0;
}

void require_written(bool ok, const std::string& message) {
    if (!ok) throw WriteError(message);
}

std::string describe_errno(int e) {
    std::string s = std::strerror(e);
    if (e == ENOSPC || e == EDQUOT) s += " (disk full?)";
    return s;
}

}  // namespace

void require_output_location(const std::string& path, const std::string& what) {
    if (path == "-") return;
    const size_t slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    struct stat st {};
    if (slash + 1 == path.size()) throw InvalidArgument(what + " " + path + ": names a folder, expected a file name");
    if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
        throw InvalidArgument(what + " " + path + ": is a folder, expected a file name");
    if (::stat(dir.c_str(), &st) != 0) throw InvalidArgument(what + " " + path + ": folder " + dir + " does not exist");
    if (!S_ISDIR(st.st_mode)) throw InvalidArgument(what + " " + path + ": " + dir + " is not a folder");
    if (::access(dir.c_str(), W_OK) != 0)
        throw InvalidArgument(what + " " + path + ": folder " + dir + " is not writable");
}

namespace {
std::string lower_extension(const std::string& path) {
    const size_t slash = path.find_last_of('/');
    const size_t dot = path.find_last_of('.');
    if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
    std::string ext = path.substr(dot);
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return ext;
}
}  // namespace

void require_image_output(const std::string& path, const std::string& what, bool sixteen_bit) {
    static const char* const kAny[] = {".png",  ".jpg", ".jpeg", ".bmp", ".tif",
                                       ".tiff", ".pgm", ".ppm",  ".pnm", ".webp"};
    static const char* const k16[] = {".png", ".tif", ".tiff", ".pgm", ".ppm", ".pnm"};
    const std::string ext = lower_extension(path);
    auto in = [&](const auto& list) {
        for (const char* e : list)
            if (ext == e) return true;
        return false;
    };
    if (!in(kAny))
        throw InvalidArgument(what + " " + path + ": unknown image extension '" + ext +
                              "' (expected .png, .jpg, .bmp, .tif, .pgm, .ppm or .webp)");
    if (sixteen_bit && !in(k16))
        throw InvalidArgument(what + " " + path + ": " + ext + " cannot hold 16-bit samples; use .png or .tif");
}

void write_file_atomic(const std::string& path, std::string_view bytes, const std::string& what) {
    write_file_atomic(path, std::vector<std::string_view>{bytes}, what);
}

void write_file_atomic(const std::string& path, const std::vector<std::string_view>& pieces, const std::string& what) {
    // After SIGINT/SIGTERM nothing new is written: the command ends with what it had finished.
    throw_if_interrupted();
    const size_t slash = path.find_last_of('/');
    const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path.substr(0, slash));
    const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    require_written(!name.empty(), what + " " + path + ": names a folder, expected a file name");
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
        require_written(!S_ISDIR(st.st_mode), what + " " + path + ": is a directory, expected a file name");
        // Devices and pipes (/dev/stdout, /dev/full) cannot be renamed over: write them in place.
        if (!S_ISREG(st.st_mode)) {
            const int fd = ::open(path.c_str(), O_WRONLY);
            require_written(fd >= 0, what + " " + path + ": cannot open for writing: " + describe_errno(errno));
            int err = write_all(fd, pieces);
            if (::close(fd) != 0 && !err) err = errno;
            require_written(!err, what + " " + path + ": write failed: " + describe_errno(err));
            return;
        }
    }
    struct stat dst {};
    require_written(::stat(dir.c_str(), &dst) == 0, what + " " + path + ": folder " + dir + " does not exist");
    require_written(S_ISDIR(dst.st_mode), what + " " + path + ": " + dir + " is not a folder");

    const std::string temp = dir + "/." + name + ".partial-" + std::to_string(::getpid());
    const int slot = claim_temp_slot(temp);
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) {
        const int e = errno;
        release_temp_slot(slot);
        throw WriteError(what + " " + path + ": cannot create a file in " + dir + ": " + describe_errno(e));
    }
    int err = write_all(fd, pieces);
    // Delayed allocation can report a full disk only at fsync or close: check both.
    if (!err && ::fsync(fd) != 0 && errno != EINVAL && errno != EROFS) err = errno;
    if (::close(fd) != 0 && !err) err = errno;
    if (!err && ::rename(temp.c_str(), path.c_str()) != 0) err = errno;
    if (err) ::unlink(temp.c_str());
    release_temp_slot(slot);
    require_written(!err, what + " " + path + ": write failed: " + describe_errno(err));
}

namespace {

void require_grace(unsigned grace_seconds, const char* who) {
    require(grace_seconds >= 1 && grace_seconds <= 3600,
            std::string(who) + ": the grace period must be 1..3600 seconds, got " + std::to_string(grace_seconds));
}

// The engine's handler for SIGINT and SIGTERM; with `previous`, the dispositions it replaces are
// stored there (SIGINT, SIGTERM), and a signal the host ignores (a worker process's SIGINT) stays
// ignored.
void set_engine_handlers(struct sigaction* previous) {
    struct sigaction sa {};
    sa.sa_handler = on_interrupt;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESTART;
    const int signals[2] = {SIGINT, SIGTERM};
    for (int i = 0; i < 2; ++i) {
        if (previous) {
            ::sigaction(signals[i], nullptr, &previous[i]);
            if (previous[i].sa_handler == SIG_IGN) continue;
        }
        ::sigaction(signals[i], &sa, nullptr);
    }
}

std::mutex g_scope_mutex;
int g_open_scopes = 0;                // guarded by g_scope_mutex, as are the two below
struct sigaction g_host_handlers[2];  // the host program's SIGINT and SIGTERM, while scopes are open
std::thread g_watchdog;
std::mutex g_watchdog_mutex;
std::condition_variable g_watchdog_wake;
bool g_watchdog_stop = false;  // guarded by g_watchdog_mutex

// While scopes are open: ends the process at the grace's end after a first signal. It looks
// every 50 ms and wakes at once when told to stop (a call's end does not wait for it).
void watch_grace() {
    using Clock = std::chrono::steady_clock;
    Clock::time_point deadline{};
    std::unique_lock<std::mutex> lock(g_watchdog_mutex);
    while (!g_watchdog_wake.wait_for(lock, std::chrono::milliseconds(50), [] { return g_watchdog_stop; })) {
        const int sig = g_signal.load();
        if (!sig) continue;
        if (deadline == Clock::time_point{}) deadline = Clock::now() + std::chrono::seconds(g_grace_seconds.load());
        if (Clock::now() >= deadline) on_grace_over(sig);
    }
}

}  // namespace

void install_interrupt_handlers(unsigned grace_seconds) {
    require_grace(grace_seconds, "install_interrupt_handlers");
    static std::once_flag once;
    std::call_once(once, [grace_seconds] {
        g_grace_seconds.store(grace_seconds);
        g_grace_by_alarm.store(true);
        set_engine_handlers(nullptr);
        struct sigaction grace {};
        grace.sa_handler = on_grace_over;
        sigemptyset(&grace.sa_mask);
        grace.sa_flags = SA_RESTART;
        ::sigaction(SIGALRM, &grace, nullptr);
    });
}

unsigned stop_grace_from_environment() {
    const char* v = std::getenv("OFFNET_STOP_GRACE_S");
    if (!v || !*v) return kDefaultStopGraceSeconds;
    const std::string text = v;
    const bool digits = text.size() <= 4 && text.find_first_not_of("0123456789") == std::string::npos;
    const unsigned seconds = digits ? static_cast<unsigned>(std::stoul(text)) : 0;
    if (seconds < 1 || seconds > 3600)
        throw InvalidArgument(
            "OFFNET_STOP_GRACE_S='" + printable(text) +
            "': expected whole seconds from 1 to 3600 (after a first SIGINT/SIGTERM the tool exits anyway)");
    return seconds;
}

InterruptScope::InterruptScope(unsigned grace_seconds) : exceptions_at_entry_(std::uncaught_exceptions()) {
    require_grace(grace_seconds, "InterruptScope");
    const std::lock_guard<std::mutex> lock(g_scope_mutex);
    if (g_open_scopes++ == 0) {
        g_signal.store(0);
        g_grace_seconds.store(grace_seconds);
        {
            const std::lock_guard<std::mutex> stop(g_watchdog_mutex);
            g_watchdog_stop = false;
        }
        try {
            g_watchdog = std::thread(watch_grace);
        } catch (...) {
            --g_open_scopes;  // no scope, and the host's handlers not yet taken
            throw;
        }
        set_engine_handlers(g_host_handlers);
    }
}

InterruptScope::~InterruptScope() {
    int sig = 0;
    {
        const std::lock_guard<std::mutex> lock(g_scope_mutex);
        if (--g_open_scopes != 0) return;
        {
            const std::lock_guard<std::mutex> stop(g_watchdog_mutex);
            g_watchdog_stop = true;
        }
        g_watchdog_wake.notify_all();
        g_watchdog.join();
        ::sigaction(SIGINT, &g_host_handlers[0], nullptr);
        ::sigaction(SIGTERM, &g_host_handlers[1], nullptr);
        sig = g_signal.exchange(0);
    }
    // Outside the lock: the host's handler runs now, and may open a scope itself.
    if (sig && std::uncaught_exceptions() == exceptions_at_entry_) ::raise(sig);
}

int interrupt_signal() { return g_signal.load(); }

void throw_if_interrupted() {
    const int sig = g_signal.load();
    if (sig) throw Interrupted(sig, std::string("interrupted by ") + (sig == SIGINT ? "SIGINT" : "SIGTERM"));
}

}  // namespace offnet
