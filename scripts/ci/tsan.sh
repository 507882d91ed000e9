#!/usr/bin/env bash
# ThreadSanitizer: the library and the tests that run threads (sequence pipelining; two threads
# on one engine with validation messages from both; two threads allocating under the fault hook),
# built into build-tsan with -DOFFNET_TSAN=ON and run on lavapipe with the validation layers on.
# Any report fails the run (halt_on_error). Mesa, the validation layers and GDAL are not
# instrumented: scripts/ci/tsan.supp says which of their interceptor calls are ignored and why.
# Usage: scripts/ci/tsan.sh [gtest filter]   (JOBS=n for the build; default: all cores)
set -euo pipefail
cd "$(dirname "$0")/../.."
tests=(test_sequence_pipelining test_threads test_vk_faults)
# Which tests of each binary run (a gtest filter as the first argument replaces these). TSan reports
# races only between threads a test runs, so of the fault tests only the one with two threads runs
# here: the others are single-threaded whole-model uploads and frames (~2.5 min under TSan on a
# 2-core Zen 3) that the fast suite and the ASan build run.
declare -A filter=([test_sequence_pipelining]='*' [test_threads]='*' [test_vk_faults]='VkFaults.TwoThreads*')
cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DOFFNET_TSAN=ON >/dev/null
cmake --build build-tsan -j"${JOBS:-$(nproc)}" --target offnet "${tests[@]}"
export OFFNET_VALIDATE=1
export VK_ICD_FILENAMES=/usr/share/vulkan/icd.d/lvp_icd.$(uname -m).json
export LP_NATIVE_VECTOR_WIDTH="${LP_NATIVE_VECTOR_WIDTH:-256}"
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/scripts/ci/tsan.supp"
# TSan aborts when a library named by a called_from_lib suppression is unloaded, and the loader
# dlcloses the layer and the ICD with every VkInstance: preloaded, they stay resident.
lvp=$(sed -n 's/.*"library_path": *"\([^"]*\)".*/\1/p' "$VK_ICD_FILENAMES")
preload="libVkLayer_khronos_validation.so $lvp"
for t in "${tests[@]}"; do
  echo "=== ThreadSanitizer: $t"
  LD_PRELOAD="$preload" "build-tsan/tests/$t" --gtest_filter="${1:-${filter[$t]}}"
done
echo "=== ThreadSanitizer: no reports"
