#!/usr/bin/env bash
# The four Debian packages (README, "Debian packages"): liboffnet0, offnet, liboffnet-dev and
# python3-offnet. A Release build without the test suite in BUILD_DIR (default build-deb), then
# CPack; the .deb files land in BUILD_DIR. Installs the build's Debian packages first (setup.sh).
# usage: scripts/ci/package.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
BUILD="${1:-build-deb}"
scripts/setup.sh
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DOFFNET_BUILD_TESTS=OFF >/dev/null
cmake --build "$BUILD" --target package -j"$(nproc)" >/dev/null
ls -1 "$BUILD"/*.deb
