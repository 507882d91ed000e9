// The one error type of the engine: every failure (bad input, Vulkan call, parity check) becomes
// an offnet::Error whose message names the thing and what was expected.
#pragma once
#include <stdexcept>
#include <string>

#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Text from a file, a report or the environment, made safe to put in a message that reaches a
// terminal: control characters (C0, DEL and C1, where an ESC or a CR could retitle the window,
// clear it or forge a line) and bytes that are not UTF-8 become \xNN; valid UTF-8 stays as it is.
// `keep_newlines`: '\n' and '\t' pass (an error message of several lines, written by the engine).
std::string printable(const std::string& text, bool keep_newlines = false);

// The requested Vulkan device (--device index or name) does not exist: a usage error (exit 2).
class DeviceNotFound : public Error {
public:
    using Error::Error;
};

// A value the caller chose that the engine cannot take (a size, a format, a flag's value): a usage
// error (exit 2), as opposed to a bad file or a failed device (exit 1).
class InvalidArgument : public Error {
public:
    using Error::Error;
};

// The Vulkan device was lost (VK_ERROR_DEVICE_LOST): the Engine that saw it refuses all further
// device work with this error; a new Engine may work (a driver reset, a transient fault).
class DeviceLost : public Error {
public:
    using Error::Error;
};

// An output could not be written (full disk, I/O error, missing folder): never a per-frame skip,
// the whole command fails (exit 1).
class WriteError : public Error {
public:
    using Error::Error;
};

// A device memory allocation failed (VK_ERROR_OUT_OF_DEVICE_MEMORY or _HOST_MEMORY); the message
// names the buffer and its size. Nothing of the failed operation is left allocated, and the same
// Engine stays usable (a smaller size or --fp16-storage may fit).
class OutOfDeviceMemory : public Error {
public:
    using Error::Error;
};

// SIGINT or SIGTERM arrived (see file_io.hpp); the CLI exits with 128 + signal().
class Interrupted : public Error {
public:
    Interrupted(int signal_number, const std::string& message) : Error(message), signal_(signal_number) {}
    int signal() const { return signal_; }

private:
    int signal_;
};

// Throws offnet::Error(message) when cond is false. Never compiled out (unlike assert).
inline void require(bool cond, const std::string& message) {
    if (!cond) throw Error(message);
}

}  // namespace offnet
OFFNET_PUBLIC_END
