#!/usr/bin/env bash
# The whole test suite, as CI runs it: set-up, Release build, the suite on lavapipe with the
# validation layers at LP_NATIVE_VECTOR_WIDTH = 128, 256 and 512 (subgroup sizes 4, 8, 16), the
# full-size network parity once (every model), then an ASan+UBSan build running the fast subset
# (without the whole-network tests: 805 MB of SNE-RoadSeg weights under ASan), a ThreadSanitizer
# build running the tests that use threads (scripts/ci/tsan.sh), then a find_package(offnet)
# consumer build against `cmake --install`. Warnings are errors in this build, the formatting and
# clang-tidy checks run (scripts/ci/lint.sh), and a golden-data skip is a failure
# (OFFNET_REQUIRE_GOLDEN=1: the set-up installs python3-torch, scipy and opencv, so a skip here is
# a broken set-up, not a pass).
set -euo pipefail
cd "$(dirname "$0")/.."
# Each stage's minutes, printed as a table when the script ends (passed or not), so that a run
# near CI's limit shows where its time went (docs/architecture.md, "Where CI's time goes").
stage_names=(); stage_seconds=(); stage_start=$SECONDS
stage() {
  if [ ${#stage_names[@]} -gt 0 ]; then stage_seconds+=($((SECONDS - stage_start))); fi
  stage_names+=("$1"); stage_start=$SECONDS
  echo "=== $1"
}
print_stage_minutes() {
  local rc=$? i
  if [ ${#stage_names[@]} -gt ${#stage_seconds[@]} ]; then stage_seconds+=($((SECONDS - stage_start))); fi
  echo "=== minutes per stage (exit status $rc)"
  for i in "${!stage_names[@]}"; do
    awk -v s="${stage_seconds[$i]}" -v name="${stage_names[$i]}" 'BEGIN { printf "%7.1f  %s\n", s / 60, name }'
  done
  awk -v s="$SECONDS" 'BEGIN { printf "%7.1f  total\n", s / 60 }'
}
trap print_stage_minutes EXIT
stage "set-up (scripts/setup.sh)"
scripts/setup.sh
stage "Release build, warnings as errors"
scripts/build.sh -DOFFNET_WERROR=ON
stage "formatting (clang-format-14) and static analysis (clang-tidy-14)"
scripts/ci/lint.sh
export OFFNET_VALIDATE=1
export OFFNET_REQUIRE_GOLDEN=1
# lavapipe only, even on a machine with a GPU: CI parity is defined on it.
export VK_ICD_FILENAMES=/usr/share/vulkan/icd.d/lvp_icd.$(uname -m).json
# Tests that reach no Vulkan device (file readers, the CPU references against PyTorch/SciPy/
# OpenCV, metrics, checkpoints) and the CLI bookkeeping tests (shards and records, point-cloud
# readers, the portability report, whose own --lavapipe-widths child runs at 128): the
# vector width cannot change what they check, so they run once, at 256. So do the CLI's own tests
# (CliEndToEnd, CliModels: flags, outputs, reports, exit codes; ~230 s a width on a 2-core Zen 3
# once each width compiled its own shaders): the kernels they dispatch are checked at every width
# by Ops, OpStorages, NetworkParity, SneRoadSegParity, FuseNetParity and GpuFramePipeline, and
# `validate` at 128 by the portability test's child (scripts/portability.sh runs all three).
once='^(Sharding|PointClouds|Portability|CliEndToEnd|CliModels|DenseDepth|Evaluation|Geometric|Images|InputFiles|Interrupts|KittiCalib'
once+='|LabelFromGt|LidarScan|Metrics|NpyReader|OrfdCalib|OrfdDataset|OutputFiles|PredictionOutputs|PrepareInputs'
once+='|Projection|RefVsTorch|ScoreFrame|Sne|TorchCheckpoint|LegacyCheckpoint|Safetensors|NetConfig|GoldenCheckpoint'
# The CPU-only readers, the sequence loop (the geometric baseline on the CPU reference) and the
# buffer planner (host-only).
once+='|Calib|RunSequence|BufferPlan'
# The OFF-Net ablation variants run b2's kernels (whose width coverage is NetworkParity's) on fewer
# stages or other inputs: their parity once, at 256.
once+='|AblationParity|AblationVariants)\.'
# The CNNs' form tests check which form each conv takes and that the forms agree at one size; the
# forms' kernels are the op tests' (CnnOps, FuseNetOps) at every width: once, at 256 (~17 s each a
# width).
once+='|^(SneRoadSegModel|FuseNetModel)\.EachConvTakesItsRecordedFormAndTheFormsAgree$'
# The networks' fp16-storage parity checks the wiring of the fp16 forms, whose kernels the
# OpStorages tests check at every width: once, at 256 (~50 s and ~100 s at 128 and 512 with a
# cold shader cache, as on a fresh CI machine).
once+='|^NetworkParity\.B2SmallGpuFp16Storage$|^SneRoadSegParity\.Sne96x64DeviceFp16Storage$'
# ctest runs two tests at a time on CI's 2 cores (JOBS: one per core): much of a test's time is
# single-threaded (lavapipe's JIT compile, the validation layers, the CPU references), so -j1
# left a core idle (this whole script: 4932 s at -j1 on CI's machine, CI's run of 5db6f6b,
# 2026-12-17). With one shader cache per width (each width compiles cold) a clean clone took 5423 s
# on a 2-core AMD EPYC Zen 3 as fast as CI's machine (2026-12-17, before 34be27a), over CI's 5400 s;
# hence the "once" CLI tests, the single portability child, TSan's thread-only filter and the
# full-size parity at -j"$JOBS" (its CPU references are single-threaded; tests/CMakeLists.txt keeps
# one model's runs, a shared golden and the most memory, from overlapping): 952 -> 728 s there.
JOBS=${JOBS:-$(nproc)}
for width in 128 256 512; do
  stage "test suite (fast) on lavapipe, LP_NATIVE_VECTOR_WIDTH=$width"
  skip=(); [ "$width" = 256 ] || skip=(-E "$once")
  LP_NATIVE_VECTOR_WIDTH=$width ctest --no-tests=error --test-dir build -L fast --output-on-failure -j"$JOBS" "${skip[@]}"
done
# Any conformant device, on lavapipe: the fast suite again with the engine seeing only the limits
# Vulkan 1.1 requires of every device (OFFNET_DEVICE_LIMITS=minimum: 65536 texels a view, 2^27 bytes
# a storage binding, 128 invocations, no fp16 or int64), so every storage-buffer input form
# (the `_ssbo` variants) and every fallback runs; once, at 256, without the "once" tests.
stage "test suite (fast) at Vulkan's minimum limits (OFFNET_DEVICE_LIMITS=minimum), LP_NATIVE_VECTOR_WIDTH=256"
OFFNET_DEVICE_LIMITS=minimum LP_NATIVE_VECTOR_WIDTH=256 ctest --no-tests=error --test-dir build -L fast --output-on-failure -j"$JOBS" -E "$once"
# A second, independent implementation: SwiftShader (Chromium's software Vulkan, in the chromium
# package the set-up installs): 65536 texels a view, subgroup size 4, no int64 or fp16, and a
# compiler that takes the compact register blocks. Every op test, the sensor pipeline on the
# device, the storage kinds and one network's parity.
stage "SwiftShader: ops, sensor pipeline, storage kinds, OFF-Net b1 parity"
VK_ICD_FILENAMES=/usr/lib/chromium/vk_swiftshader_icd.json ctest --no-tests=error --test-dir build --output-on-failure -j"$JOBS" \
  -R '^(Ops|CnnOps|OpStorages|GpuProjection|GpuRasterize|GpuSne|GpuPrepare|GpuFramePipeline)\.|^NetworkParity\.B1SmallCpuAndGpu$'
# Hundreds of crafted bad inputs through the CLI under a memory cap (tests/hostile/): once, not per
# width (the parsers and checks do not depend on it).
stage "hostile inputs (tests/hostile), LP_NATIVE_VECTOR_WIDTH=256"
LP_NATIVE_VECTOR_WIDTH=256 ctest --no-tests=error --test-dir build -L hostile --output-on-failure -j"$JOBS"
# The Python package (python/tests, pytest): bit for bit against the tool at this width; once, as
# the kernels' width coverage is the C++ suite's.
stage "Python package (pytest), LP_NATIVE_VECTOR_WIDTH=256"
LP_NATIVE_VECTOR_WIDTH=256 ctest --no-tests=error --test-dir build -L python --output-on-failure -j"$JOBS"
# Many machines: the GNU parallel recipe of docs/library.md as written (a login file holding ":", this
# machine) and the sbatch scripts on a one-node Slurm cluster started here (slurmctld + slurmd on
# localhost); each checks that the merged metrics equal one unsharded run's.
stage "many machines (tests/cluster): GNU parallel and a one-node Slurm cluster"
rm -rf build/cluster-synthetic
/usr/bin/python3 scripts/golden/make_synthetic_orfd.py --out build/cluster-synthetic --width 320 --height 180 \
  --splits testing --sequences 2 --frames 3 --seed 3 >/dev/null
LP_NATIVE_VECTOR_WIDTH=256 tests/cluster/test_parallel.sh build/offnet build/cluster-synthetic
LP_NATIVE_VECTOR_WIDTH=256 tests/cluster/test_slurm.sh build/offnet build/cluster-synthetic
if [ "${OFFNET_SKIP_FULL:-0}" != "1" ]; then
  # Every model at 1280x704, CPU + GPU, once at 256: the kernels' width coverage is the fast
  # suite's (every op and the small-size parity of every model at 128, 256 and 512).
  stage "full-size parity (OFF-Net b2, SNE-RoadSeg, FuseNet at 1280x704), LP_NATIVE_VECTOR_WIDTH=256"
  LP_NATIVE_VECTOR_WIDTH=256 ctest --no-tests=error --test-dir build -L full --output-on-failure -j"$JOBS"
fi
stage "ASan + UBSan build, fast subset"
# The subset leaves out the whole-network tests (asan_skip_tests). The test executables all of
# whose fast tests it leaves out, and tests/full's, are not built here: their compile was minutes of
# a stage near CI's limit for no test. The Release build's listing checks that claim, so an
# executable that gains a test the subset runs fails here instead of going unbuilt and unrun.
asan_skip_tests="Parity|Network|CliModels|SneRoadSegModel|FuseNetModel|Portability"
asan_unbuilt="test_cli_models test_network test_portability test_sne_roadseg"
asan_unbuilt_full="test_fusenet_full test_network_full test_sne_roadseg_full"
ctest --test-dir build -N -L fast -E "$asan_skip_tests" --show-only=json-v1 | /usr/bin/python3 -c '
import json, os, sys
unbuilt = set(sys.argv[1].split())
runs = {os.path.basename(t["command"][0]) for t in json.load(sys.stdin)["tests"]}
if runs & unbuilt:
    sys.exit("ASan stage: the subset runs tests of %s, which it does not build" % sorted(runs & unbuilt))
' "$asan_unbuilt"
# One parallel build of `all` without them (make runs the goals of `--target a b ...` one by one).
asan_not_built="$asan_unbuilt $asan_unbuilt_full"
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DOFFNET_SANITIZE=ON \
  -DOFFNET_TESTS_NOT_BUILT="${asan_not_built// /;}" >/dev/null
cmake --build build-asan -j"$(nproc)"
# Leak checking off: the Vulkan loader and Mesa keep process-lifetime allocations.
# At 256, like the stages above, so that it reuses their compiled shaders (one Mesa shader cache per
# width: include/offnet/lavapipe_shader_cache.hpp).
ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 LP_NATIVE_VECTOR_WIDTH=256 \
  ctest --no-tests=error --test-dir build-asan -L fast -E "$asan_skip_tests" --output-on-failure -j"$JOBS"
stage "ThreadSanitizer build: sequence pipelining, two threads on one engine, two threads under the fault hook"
scripts/ci/tsan.sh
stage "libFuzzer, 10 s per parser (scripts/ci/fuzz.sh; each ran 10 minutes clean when written)"
FUZZ_BUILD_JOBS="$JOBS" scripts/ci/fuzz.sh --regressions
FUZZ_BUILD_JOBS="$JOBS" scripts/ci/fuzz.sh 10
stage "install + find_package(offnet) consumer"
rm -rf build/install-root build/consumer
cmake --install build --prefix build/install-root >/dev/null
cmake -S tests/consumer -B build/consumer -DCMAKE_PREFIX_PATH="$PWD/build/install-root" >/dev/null
cmake --build build/consumer >/dev/null
# Run inside its build folder: it writes a scratch consumer.npy there, not in the checkout.
(cd build/consumer && LD_LIBRARY_PATH="$OLDPWD/build/install-root/lib" ./offnet_consumer)
stage "Debian package (CPack): extracted with dpkg -x, its demo and validate away from the checkout"
LP_NATIVE_VECTOR_WIDTH=256 tests/install/test_deb.sh build
tests/install/test_completion.sh build/offnet
echo "=== all tests passed"
