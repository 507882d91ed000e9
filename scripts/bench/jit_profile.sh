#!/usr/bin/env bash
# What lavapipe's JIT made of a kernel, and where its time goes (a benchmark aid, not a test):
# runs `offnet bench --ops --op NAME` long enough to sample it with perf, copies the JIT's
# executable anonymous mappings out of the running process (/proc/PID/mem), disassembles them
# and prints the hottest 256-byte blocks with their share of the samples and an instruction mix
# (512-bit zmm vs 256-bit ymm registers, multiplies, adds, fused multiply-adds, stack traffic).
#   scripts/bench/jit_profile.sh 'NAME' [ROUNDS] [OUT_DIR]   (default 300 rounds, build/jit-profile)
# Env: BUILD (default build), LP_NATIVE_VECTOR_WIDTH and the OFFNET_* tuning switches pass
# through. Needs perf (Debian: linux-perf) and objdump (binutils), and root or
# kernel.perf_event_paranoid <= 1 plus ptrace rights on the child (same user).
# docs/lavapipe-performance.md ("What the JIT makes of a kernel") reads its output.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${BUILD:-$ROOT/build}
OP=${1:?usage: scripts/bench/jit_profile.sh 'KERNEL NAME' [ROUNDS] [OUT_DIR]}
ROUNDS=${2:-300}
OUT=${3:-$BUILD/jit-profile}
for tool in perf objdump; do
  command -v "$tool" >/dev/null || { echo "jit_profile.sh: needs $tool (apt-get install linux-perf binutils)" >&2; exit 2; }
done
mkdir -p "$OUT"
"$BUILD/offnet" bench --ops --rounds "$ROUNDS" --op "$OP" >"$OUT/bench.log" 2>&1 &
PID=$!
trap 'kill "$PID" 2>/dev/null || true' EXIT
sleep 5  # past the warm-up: the JIT has compiled the kernel and it is running
kill -0 "$PID" 2>/dev/null || { echo "jit_profile.sh: the benchmark ended before sampling (more ROUNDS?):" >&2; cat "$OUT/bench.log" >&2; exit 1; }
perf record -F 2000 -p "$PID" -o "$OUT/perf.data" -- sleep 4 >/dev/null 2>&1
# The JIT's code: executable mappings backed by no file.
awk '$2 ~ /x/ && $6 == "" {print $1}' "/proc/$PID/maps" >"$OUT/jit_ranges.txt"
rm -f "$OUT"/jit_*.bin
/usr/bin/python3 - "$PID" "$OUT" <<'PY'
import sys
pid, out = int(sys.argv[1]), sys.argv[2]
with open(f'/proc/{pid}/mem', 'rb') as mem:
    for line in open(f'{out}/jit_ranges.txt'):
        start, end = (int(x, 16) for x in line.strip().split('-'))
        mem.seek(start)
        open(f'{out}/jit_{start:x}.bin', 'wb').write(mem.read(end - start))
PY
kill "$PID" 2>/dev/null || true
wait "$PID" 2>/dev/null || true
trap - EXIT
for bin in "$OUT"/jit_*.bin; do
  base=${bin##*/jit_}; base=${base%.bin}
  objdump -D -b binary -mi386:x86-64 --adjust-vma=0x"$base" "$bin"
done >"$OUT/jit.asm"
perf report -i "$OUT/perf.data" --sort sym --stdio 2>/dev/null | grep '\[\.\]' >"$OUT/hot.txt" || true
/usr/bin/python3 - "$OUT" <<'PY'
import collections, re, sys
out = sys.argv[1]
blocks, jit, total = collections.Counter(), 0.0, 0.0
for line in open(f'{out}/hot.txt'):
    fields = line.split()
    share = float(fields[0].rstrip('%'))
    total += share
    if re.fullmatch(r'0x[0-9a-f]+', fields[2]):
        jit += share
        blocks[int(fields[2], 16) // 256 * 256] += share
asm = open(f'{out}/jit.asm').read()
mix = {name: len(re.findall(pattern, asm)) for name, pattern in [
    ('zmm', r'%zmm'), ('ymm', r'%ymm'), ('vmulps', r'\svmulps\s'), ('vaddps', r'\svaddps\s'),
    ('vfmadd', r'\svfmadd'), ('stack refs', r'\(%rsp')]}
print(f'samples in JIT code: {jit:.1f}% (of {total:.1f}% attributed)')
print('instruction mix of the JIT code: ' + ', '.join(f'{k} {v}' for k, v in mix.items()))
print('hottest 256-byte blocks (disassembly in jit.asm):')
for addr, share in blocks.most_common(8):
    print(f'  0x{addr:x}  {share:5.1f}%')
PY
echo "files: $OUT (bench.log, perf.data, jit.asm, hot.txt)"
