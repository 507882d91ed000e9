// The public API's symbol visibility. The library is built with -fvisibility=hidden: only what
// the headers in include/offnet/ declare between OFFNET_PUBLIC_BEGIN and OFFNET_PUBLIC_END is
// exported from liboffnet.so (classes with their typeinfo, so exceptions thrown inside the
// library are caught by type outside). Everything under host/ and model/ stays internal: an
// application that reaches for it fails to link. Every public header wraps its declarations so
// (cmake/check_layers.cmake checks that it does).
#pragma once

#if defined(_WIN32)
#define OFFNET_PUBLIC_BEGIN
#define OFFNET_PUBLIC_END
#else
#define OFFNET_PUBLIC_BEGIN _Pragma("GCC visibility push(default)")
#define OFFNET_PUBLIC_END _Pragma("GCC visibility pop")
#endif
