// OFFNET_GOLDEN_SKIP(): where golden data cannot be made because /usr/bin/python3 lacks torch,
// numpy, scipy or cv2. On a developer's machine the test is skipped with the reason; where
// OFFNET_REQUIRE_GOLDEN=1 (scripts/test.sh sets it: CI installs those packages, so a skip there is
// a broken set-up, not a pass) it is a failure with the same reason. Use as GTEST_SKIP():
//   if (!test::python_torch_available()) OFFNET_GOLDEN_SKIP() << "python3-torch missing";
#pragma once
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

namespace offnet_golden {
inline bool required() {
    const char* v = std::getenv("OFFNET_REQUIRE_GOLDEN");
    return v && std::strcmp(v, "1") == 0;
}
}  // namespace offnet_golden

#define OFFNET_GOLDEN_SKIP()                                                                                        \
    return ::testing::internal::AssertHelper(::offnet_golden::required() ? ::testing::TestPartResult::kFatalFailure \
                                                                         : ::testing::TestPartResult::kSkip,        \
                                             __FILE__, __LINE__,                                                    \
                                             ::offnet_golden::required()                                            \
                                                 ? "golden data cannot be made and OFFNET_REQUIRE_GOLDEN=1"         \
                                                 : "") = ::testing::Message()
