#!/usr/bin/env bash
# CI test of the Debian packages: builds them (CPack, `--target package`; scripts/ci/package.sh does
# the same in a build without the tests) and checks the four as Debian splits a library:
# liboffnet0 (the library, its Vulkan and OpenCV packages declared), offnet (the tool, data, man
# page, completion), liboffnet-dev (headers, .so link, CMake and pkg-config files) and
# python3-offnet (Debian's dist-packages); each of the last three needs liboffnet0 of the same
# version, and no file is in two packages. All four are extracted with dpkg -x into one scratch
# root (not installed: the system untouched) and run there with the source tree out of the way:
# `offnet --version`, `demo` and `validate` must find the bundled data beside the binary, the
# library through the binary's $ORIGIN RPATH; pkg-config must find the library; the Python
# package must import from the root's dist-packages with the root's library and data.
# usage: tests/install/test_deb.sh BUILD_DIR
set -euo pipefail
BUILD="$(realpath "${1:?usage: $0 BUILD_DIR}")"
fail() { echo "test_deb: FAIL: $*" >&2; exit 1; }
rm -f "$BUILD"/*.deb
cmake --build "$BUILD" --target package >/dev/null
version=$(sed -n 's/^project(offnet VERSION \([0-9.]*\).*/\1/p' "$(dirname "$0")/../../CMakeLists.txt")
declare -A deb
for name in liboffnet0 offnet liboffnet-dev python3-offnet; do
  deb[$name]=$(ls "$BUILD"/"${name}"_"${version}"_*.deb 2>/dev/null | head -n 1)
  [ -n "${deb[$name]}" ] || fail "no ${name}_${version}_*.deb in $BUILD ($(ls "$BUILD"/*.deb | xargs -n1 basename | tr '\n' ' '))"
  echo "test_deb: $(basename "${deb[$name]}"): $(du -h "${deb[$name]}" | cut -f1), Depends: $(dpkg-deb -f "${deb[$name]}" Depends)"
done
[ "$(ls "$BUILD"/*.deb | wc -l)" -eq 4 ] || fail "expected four packages, got: $(ls "$BUILD"/*.deb)"
depends=$(dpkg-deb -f "${deb[liboffnet0]}" Depends)
for want in libvulkan1 libopencv-imgcodecs mesa-vulkan-drivers; do
  grep -q "$want" <<<"$depends" || fail "liboffnet0's Depends lacks $want"
done
for name in offnet liboffnet-dev python3-offnet; do
  dpkg-deb -f "${deb[$name]}" Depends | grep -qF "liboffnet0 (= $version)" || fail "$name does not depend on liboffnet0 (= $version)"
done
dpkg-deb -f "${deb[python3-offnet]}" Depends | grep -q python3-numpy || fail "python3-offnet does not depend on python3-numpy"
# What each package holds (plain files and links), and that no path is in two of them.
contents() { dpkg-deb -c "${deb[$1]}" | awk '$1 !~ /^d/ {print $6}' | sed 's|^\./||'; }
holds() { contents "$1" | grep -qE "$2" || fail "$1 lacks $2"; }
lacks() { ! contents "$1" | grep -qE "$2" || fail "$1 holds $2, which belongs to another package"; }
holds liboffnet0 '^usr/lib/liboffnet\.so\.0'
lacks liboffnet0 '^usr/(include|bin)/|^usr/lib/liboffnet\.so$|pkgconfig'
holds offnet '^usr/bin/offnet$'
holds offnet '^usr/share/offnet/data/orfd-examples/'
holds offnet '^usr/share/man/man1/offnet\.1'
lacks offnet '^usr/lib/'
holds liboffnet-dev '^usr/include/offnet/freespace\.hpp$'
holds liboffnet-dev '^usr/lib/liboffnet\.so$'
holds liboffnet-dev '^usr/lib/pkgconfig/offnet\.pc$'
holds liboffnet-dev '^usr/lib/cmake/offnet/offnetConfig\.cmake$'
holds python3-offnet '^usr/lib/python3/dist-packages/offnet/__init__\.py$'
holds python3-offnet '^usr/lib/python3/dist-packages/offnet/_offnet\.cpython-.*\.so$'
holds python3-offnet '^usr/lib/python3/dist-packages/offnet/_offnet\.pyi$'
lacks python3-offnet '^usr/lib/liboffnet|^usr/share/offnet/'
twice=$(for name in "${!deb[@]}"; do contents "$name"; done | sort | uniq -d)
[ -z "$twice" ] || fail "paths in two packages: $twice"
root=$(mktemp -d /tmp/offnet-deb.XXXXXX)
trap 'rm -rf "$root"' EXIT
for name in "${!deb[@]}"; do dpkg -x "${deb[$name]}" "$root"; done
bin="$root/usr/bin/offnet"
# Away from the checkout and the build tree: no OFFNET_HOME, another working folder, and no
# library path pointing at the build.
cd "$root"
unset OFFNET_HOME LD_LIBRARY_PATH
"$bin" --version
lib=$(ldd "$bin" | awk '/liboffnet/ {print $3}')
[ "$(realpath "$lib")" = "$(realpath "$root/usr/lib/liboffnet.so.0")" ] ||
  { echo "test_deb: FAIL: the extracted offnet loads $lib, not the package's library" >&2; exit 1; }
"$bin" demo --out "$root/demo_out" --verbose >"$root/demo.txt" 2>&1 ||
  { cat "$root/demo.txt" >&2; echo "test_deb: FAIL: demo" >&2; exit 1; }
grep -q "$root/usr/share/offnet/data/orfd-examples" "$root/demo.txt" ||
  { cat "$root/demo.txt" >&2; echo "test_deb: FAIL: demo did not read the package's data" >&2; exit 1; }
ls "$root"/demo_out/*_overlay.png >/dev/null
"$bin" validate --variant b1 --size 64x64 --json "$root/validate.json" >"$root/validate.txt" 2>&1 ||
  { cat "$root/validate.txt" >&2; echo "test_deb: FAIL: validate" >&2; exit 1; }
python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert r['passed'] and '/usr/share/offnet/data' in r['frame'], r['frame']" \
  "$root/validate.json"
PKG_CONFIG_PATH="$root/usr/lib/pkgconfig" pkg-config --libs offnet | grep -q -- "-loffnet" ||
  { echo "test_deb: FAIL: pkg-config does not find offnet" >&2; exit 1; }
# The man page and the bash completion are in the package.
grep -q -- "^.SH EXAMPLES" "$root/usr/share/man/man1/offnet.1" || { echo "test_deb: the man page has no EXAMPLES" >&2; exit 1; }
grep -q -- "shard" "$root/usr/share/man/man1/offnet.1" ||
  { echo "test_deb: FAIL: the man page lacks eval's flags" >&2; exit 1; }
[ -f "$root/usr/share/bash-completion/completions/offnet" ] ||
  { echo "test_deb: FAIL: no bash completion in the package" >&2; exit 1; }
# python3-offnet from the root's dist-packages: its library and data, not the build tree's.
probe='import offnet; print(offnet.__file__); print(offnet.data_dir()); print([l.split()[-1] for l in open("/proc/self/maps") if "liboffnet.so" in l][0]); print(offnet.Freespace(model="geometric", size=(320, 192)).device)'
mapfile -t py < <(PYTHONPATH="$root/usr/lib/python3/dist-packages" /usr/bin/python3 -c "$probe" || echo "python failed")
[ "${#py[@]}" -eq 4 ] || fail "the Python probe printed: ${py[*]}"
[ "${py[0]}" = "$root/usr/lib/python3/dist-packages/offnet/__init__.py" ] || fail "python3-offnet imported ${py[0]}"
[ "$(realpath "${py[1]}")" = "$root/usr/share/offnet/data" ] || fail "python3-offnet's data_dir() is ${py[1]}"
[ "$(realpath "${py[2]}")" = "$(realpath "$root/usr/lib/liboffnet.so.0")" ] || fail "python3-offnet loaded ${py[2]}"
echo "test_deb: PASS (four packages; demo, validate and Python from the extracted packages, data at $root/usr/share/offnet)"
