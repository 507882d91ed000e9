#include "offnet/lavapipe_shader_cache.hpp"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace offnet {

namespace {
const char kWidthFolderPrefix[] = "offnet-lp-width-";

std::string env_or_empty(const char* name) {
    const char* v = std::getenv(name);
    return v ? std::string(v) : std::string();
}
}  // namespace

std::string separate_lavapipe_shader_cache_by_width() {
    const std::string width = env_or_empty("LP_NATIVE_VECTOR_WIDTH");
    // Only the three widths lavapipe has; any other value is refused when the device opens.
    if (width != "128" && width != "256" && width != "512") return "";
    const std::string disable = env_or_empty("MESA_SHADER_CACHE_DISABLE");
    if (disable == "true" || disable == "1") return "";
    std::filesystem::path base;
    if (const std::string dir = env_or_empty("MESA_SHADER_CACHE_DIR"); !dir.empty()) {
        base = dir;
        // An earlier call's folder (a parent that set it, then started this child at another width).
        if (base.filename().empty()) base = base.parent_path();  // a trailing '/'
        if (base.filename().string().rfind(kWidthFolderPrefix, 0) == 0) base = base.parent_path();
    } else if (const std::string xdg = env_or_empty("XDG_CACHE_HOME"); !xdg.empty()) {
        base = xdg;
    } else if (const std::string home = env_or_empty("HOME"); !home.empty()) {
        base = std::filesystem::path(home) / ".cache";
    } else {
        return "";  // Mesa finds no cache folder either
    }
    const std::filesystem::path folder = base / (kWidthFolderPrefix + width);
    std::error_code ec;
    std::filesystem::create_directories(folder, ec);  // on failure Mesa runs without a cache: slower, still right
    setenv("MESA_SHADER_CACHE_DIR", folder.c_str(), 1);
    return folder.string();
}

}  // namespace offnet
