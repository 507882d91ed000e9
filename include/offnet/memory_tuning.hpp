// Process-wide allocator tuning for streaming frames (the offnet CLI calls it at start-up).
//
// Each frame allocates and frees host buffers of several MB (downloaded rgb/sn tensors, Qhull's
// triangulation memory, decoded images). glibc's malloc hands large blocks back to the kernel
// on free (munmap, heap trimming), so the next frame's allocation page-faults every 4 KiB page
// in again: measured on the 2-core VM this project is benchmarked on, ~11-14 us per page,
// 29-38 ms to first-touch one 10.8 MB tensor; the sensor pipeline ran 1.3-1.6x faster without it.
// Real-time applications avoid this the same way: keep freed memory in the process.
#pragma once
#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// Keeps freed memory for reuse: blocks up to 32 MiB come from the heap instead of fresh
// mappings, and the heap is trimmed only when over 1 GiB of it is free (glibc mallopt
// M_MMAP_THRESHOLD, M_TRIM_THRESHOLD).
// The process's resident size then stays at its peak. Returns false where the C library does
// not support it (the call is then a no-op).
bool keep_freed_memory_for_reuse();

}  // namespace offnet
OFFNET_PUBLIC_END
