#!/usr/bin/env bash
# Formatting and static analysis, as CI runs them (scripts/test.sh):
#   clang-format-14: every C++ file of the tree matches .clang-format (shaders and fuzz
#     reproducers excluded);
#   clang-tidy-14: the checks of .clang-tidy over every translation unit of the library's four
#     layers and the offnet tool (compile database build/compile_commands.json: build first).
# Usage: scripts/ci/lint.sh            check both (exit 1 on any finding)
#        scripts/ci/lint.sh --fix      reformat the tree in place (clang-format only)
#        scripts/ci/lint.sh --format   the formatting check only
set -euo pipefail
cd "$(dirname "$0")/../.."
mapfile -t cxx < <(git ls-files '*.cpp' '*.hpp' | grep -v -e '^fuzz/regressions/' -e '^shaders/')
if [ "${1:-}" = "--fix" ]; then
  clang-format-14 -i "${cxx[@]}"
  exit 0
fi
echo "lint: clang-format-14 on ${#cxx[@]} files"
clang-format-14 --dry-run --Werror "${cxx[@]}"
[ "${1:-}" = "--format" ] && exit 0
[ -f build/compile_commands.json ] || { echo "lint: build/compile_commands.json missing: run scripts/build.sh first" >&2; exit 1; }
mapfile -t tus < <(git ls-files 'core/*.cpp' 'reference/*.cpp' 'model/*.cpp' 'host/*.cpp' 'apps/*.cpp')
echo "lint: clang-tidy-14 on ${#tus[@]} translation units"
# xargs -P: one clang-tidy per core; any finding (WarningsAsErrors) makes xargs exit non-zero.
log=$(mktemp)
status=0
printf '%s\n' "${tus[@]}" | xargs -P "$(nproc)" -n 4 clang-tidy-14 -p build --quiet >"$log" 2>&1 || status=$?
grep -v -e '^[0-9]* warnings\? generated' -e '^Suppressed [0-9]* warnings' -e '^Use -header-filter' \
        -e '^Use -system-headers' "$log" || true
rm -f "$log"
if [ "$status" -ne 0 ]; then echo "lint: clang-tidy found problems (above)" >&2; exit 1; fi
echo "lint: clean"
