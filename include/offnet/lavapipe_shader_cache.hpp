// One Mesa shader cache per lavapipe vector width (the offnet CLI, the test main and the Python
// package call it at start-up, before any Vulkan call).
//
// Mesa 22.3's llvmpipe disk cache keys a compiled shader by its NIR, its variant key and the CPU,
// but not by LP_NATIVE_VECTOR_WIDTH: measured on this project's VM, a process at width 128 after
// one at 256 compiled nothing and ran the 8-lane code, while the device reported subgroup size 4.
// Tests "at 128, 256 and 512" and per-width portability reports then check one width's code.
#pragma once
#include <string>

#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// When LP_NATIVE_VECTOR_WIDTH is set (and MESA_SHADER_CACHE_DISABLE is not), points
// MESA_SHADER_CACHE_DIR at a folder of its own for that width: BASE/offnet-lp-width-W, where
// BASE is MESA_SHADER_CACHE_DIR (without an earlier call's offnet-lp-width-* suffix, so a child
// process given another width moves to that width's folder), else XDG_CACHE_HOME, else
// HOME/.cache. Creates the folder (Mesa's own mkdir is not recursive). Returns the folder, or ""
// when nothing was changed. Changes the environment: call it while the process has one thread.
std::string separate_lavapipe_shader_cache_by_width();

}  // namespace offnet
OFFNET_PUBLIC_END
