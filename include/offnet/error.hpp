// The one error type of the engine: every failure (bad input, Vulkan call, parity check) becomes
// an offnet::Error whose message names the thing and what was expected.
#pragma once
#include <stdexcept>
#include <string>

namespace offnet {

class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// The requested Vulkan device (--device index or name) does not exist: a usage error (exit 2).
class DeviceNotFound : public Error {
public:
    using Error::Error;
};

// Throws offnet::Error(message) when cond is false. Never compiled out (unlike assert).
inline void require(bool cond, const std::string& message) {
    if (!cond) throw Error(message);
}

}  // namespace offnet
