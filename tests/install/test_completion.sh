#!/usr/bin/env bash
# The bash completion (scripts/completion/offnet.bash) against the built tool: subcommands, a
# subcommand's flags, the values of an enum flag, and paths after a flag that takes a file.
# usage: tests/install/test_completion.sh BIN
set -euo pipefail
BIN="$(realpath "${1:?usage: $0 BIN}")"
# shellcheck source=/dev/null
source "$(dirname "$0")/../../scripts/completion/offnet.bash"
complete_words() {  # complete_words WORD... -> COMPREPLY for the last word
  COMP_WORDS=("$BIN" "$@")
  COMP_CWORD=$(($# ))
  COMPREPLY=()
  _offnet
  printf '%s\n' "${COMPREPLY[@]}"
}
fail() { echo "test_completion: FAIL: $*" >&2; exit 1; }
complete_words ev | grep -qx eval || fail "'offnet ev' does not complete to eval"
complete_words me | grep -qx merge || fail "'offnet me' does not complete to merge"
complete_words eval --sh | grep -qx -- --shard || fail "'offnet eval --sh' lacks --shard"
complete_words eval --sh | grep -qx -- --shard-count || fail "'offnet eval --sh' lacks --shard-count"
complete_words infer --qu | grep -qx -- --quiet || fail "'offnet infer --qu' lacks --quiet"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
touch "$tmp/weights.safetensors"
complete_words eval --weights "$tmp/wei" | grep -qx "$tmp/weights.safetensors" || fail "--weights does not complete a file"
if complete_words eval --strict "$tmp/wei" | grep -q -- "^--"; then fail "a switch took a value"; fi
complete_words infer --format "" | sort | tr '\n' ' ' | grep -qx "kitti orfd " || fail "--format does not offer orfd, kitti"
complete_words infer --model geo | grep -qx geometric || fail "--model does not complete geometric"
complete_words infer --variant fu | grep -qx fusenet || fail "--variant does not complete fusenet"
complete_words ra | grep -qx random-weights || fail "'offnet ra' does not complete to random-weights"
echo "test_completion: PASS"
