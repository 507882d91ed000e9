#!/usr/bin/env bash
# Main job on a fresh Debian 12 machine: install packages, build, run `offnet demo` on the
# bundled ORFD frames (data/orfd-examples). Pictures land in demo_out/. Extra arguments go to
# `offnet demo` (e.g. --weights best_net_RoadSeg.pth).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Only the tool (and the library it links), not the test suite: minutes less on a small machine.
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$(nproc)" --target offnet_cli
build/offnet demo --out demo_out "$@"
