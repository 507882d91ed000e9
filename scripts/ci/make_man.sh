#!/usr/bin/env bash
# Writes the man page offnet.1 from the tool's own help (help2man, Debian `help2man`): the main
# --help and --version, then every subcommand's --help as its own subsection, so the page says
# exactly what the binary does. Run by the build (CMakeLists.txt, target offnet_man).
# usage: scripts/ci/make_man.sh BIN OUT
set -euo pipefail
BIN="${1:?usage: $0 BIN OUT}"
OUT="${2:?usage: $0 BIN OUT}"
inc=$(mktemp)
trap 'rm -f "$inc"' EXIT
{
  echo "[SUBCOMMANDS]"
  for sub in $("$BIN" --help | sed -n 's/^  \([a-z][a-z-]*\) .*/\1/p'); do
    echo ".SS $sub"
    echo ".nf"
    # roff: escape backslashes, and a line starting with "." or "'" would be a request.
    "$BIN" "$sub" --help | sed -e 's/\\/\\\\/g' -e "s/^\\([.']\\)/\\\\\\&\\1/"
    echo ".fi"
  done
  # What a first session types, from the README's quick start.
  cat <<'EXAMPLES'
[EXAMPLES]
.nf
offnet devices
offnet demo                                    # bundled ORFD frames, geometric baseline
offnet random-weights --model b2 --out b2.pth  # random weights, to try the tool
offnet infer --variant b2 --data ORFD/testing/y0613_1242 --out masks
offnet infer --weights W.pth --image I.png --lidar L.bin --calib C.txt --out out
offnet eval --weights W.pth --data ORFD --split testing --json report.json
offnet eval --weights W.pth --data ORFD --shard auto --records s.jsonl   # one Slurm array task
offnet merge s*.jsonl --json merged.json
offnet validate --all-devices --json r.json --html r.html
.fi
EXAMPLES
} >"$inc"
help2man --no-info --no-discard-stderr --name "off-road freespace detection on any Vulkan device" \
  --include "$inc" --output "$OUT" "$BIN"
