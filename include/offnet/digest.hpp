// SHA-256 digests (FIPS 180-4), lower-case hex: what a report records to name the weights it ran
// and the frame list it read, so that runs on different machines can be checked to be the same
// run before their results are merged.
#pragma once
#include <string>
#include <string_view>

#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// SHA-256 of `bytes`, 64 lower-case hex digits.
std::string sha256_hex(std::string_view bytes);
// SHA-256 of a file's contents, read in 1 MiB pieces. Errors name the file (require_input_file's
// messages, and a read error).
std::string sha256_file(const std::string& path);

}  // namespace offnet
OFFNET_PUBLIC_END
