#include "offnet/memory_tuning.hpp"

#include <cstdlib>  // defines __GLIBC__ on glibc systems (checked below)
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace offnet {

bool keep_freed_memory_for_reuse() {
#if defined(__GLIBC__)
    // 32 MiB is glibc's largest mmap threshold on 64-bit (HEAP_MAX_SIZE / 2): bigger blocks
    // still get their own mapping. Setting either value also stops glibc's dynamic adjustment.
    const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024) == 1;
    const bool trim_ok = mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
    return mmap_ok && trim_ok;
#else
    return false;
#endif
}

}  // namespace offnet
