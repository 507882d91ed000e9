#!/usr/bin/env bash
# CI test of the Debian package: builds it (CPack, `--target package`), checks its declared
# dependencies, extracts it with `dpkg -x` into a scratch root (not installed: no root needed, the
# system untouched) and runs the extracted tool with the source tree out of its way: `offnet
# --version`, `offnet demo` and `offnet validate` must find the bundled data beside the binary
# (<root>/usr/share/offnet), the library through the binary's $ORIGIN RPATH, and pkg-config must
# find the library.
# usage: tests/install/test_deb.sh BUILD_DIR
set -euo pipefail
BUILD="$(realpath "${1:?usage: $0 BUILD_DIR}")"
cmake --build "$BUILD" --target package >/dev/null
deb=$(ls -t "$BUILD"/offnet_*.deb | head -n 1)
echo "test_deb: $(basename "$deb"): $(du -h "$deb" | cut -f1)"
depends=$(dpkg-deb -f "$deb" Depends)
echo "test_deb: Depends: $depends"
for want in libvulkan1 libopencv-imgcodecs mesa-vulkan-drivers; do
  grep -q "$want" <<<"$depends" || { echo "test_deb: FAIL: Depends lacks $want" >&2; exit 1; }
done
root=$(mktemp -d /tmp/offnet-deb.XXXXXX)
trap 'rm -rf "$root"' EXIT
dpkg -x "$deb" "$root"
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
echo "test_deb: PASS (demo and validate from the extracted package, data at $root/usr/share/offnet)"
