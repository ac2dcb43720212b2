#!/usr/bin/env bash
# The test command: installs what is missing, builds everything (host release, host debug with
# ASan + UBSan, the Cortex-M4F build of core and the firmware images) and runs every test
# offscreen.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
export QT_QPA_PLATFORM=offscreen
jobs=$(nproc)
# The golden-value scripts solve thousands of tiny systems: OpenBLAS threads spinning beside
# two compilers made one of them take 60 s instead of 3. (Not OMP_NUM_THREADS: nproc obeys it.)
export OPENBLAS_NUM_THREADS=1

# Each phase says when it starts, so a slow run shows where its time went.
phase() { echo "== [$(( $(date +%s) - start )) s] $*"; }

bash tools/setup.sh

phase "layers: every #include points down (DESIGN.md)"
bash tools/check-layers.sh

# First, so that the host tests find the QEMU image (tests/e2e runs it under qemu-system-arm).
phase "Cortex-M4F cross build: core/ and the firmware images (size and budget checked at link)"
cmake --preset firmware
cmake --build --preset firmware -j "$jobs"
bash tools/check-device-lib.sh build/firmware/core/libmotorlab_core.a

phase "host release: build and test"
cmake --preset host-release
cmake --build --preset host-release -j "$jobs"
MOTORLAB_QEMU_IMAGE="$PWD/build/firmware/firmware/motorlab-fw-qemu.elf" \
  ctest --preset host-release -j "$jobs"

phase "the main command without a display (tools/run.sh): the replication on the simulated device"
run_dir=$(mktemp -d)
env -u DISPLAY -u WAYLAND_DISPLAY MOTORLAB_RUN_DIR="$run_dir/replication" bash tools/run.sh \
  >"$run_dir/stdout"
cat "$run_dir/stdout"
# It ends with the summary table and the path of a report that exists.
grep -q "^step_sensorless " "$run_dir/stdout"
[ "$(tail -n 1 "$run_dir/stdout")" = "report: $run_dir/replication/report.md" ]
[ -s "$run_dir/replication/report.md" ]
rm -rf "$run_dir"

phase "host debug with AddressSanitizer + UndefinedBehaviorSanitizer: build and test"
echo "   (every test but the real-time QEMU replication, label realtime, and the two malloc-blocker"
echo "   tests, *_no_malloc, which ran above)"
cmake --preset host-debug
cmake --build --preset host-debug -j "$jobs"
MOTORLAB_QEMU_IMAGE="$PWD/build/firmware/firmware/motorlab-fw-qemu.elf" \
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 ctest --preset host-debug -j "$jobs" -LE realtime

if [ -x tools/fuzz.sh ]; then
  phase "protocol decoder fuzzing (bounded)"
  bash tools/fuzz.sh "${MOTORLAB_FUZZ_SECONDS:-60}"
fi

echo "== all checks passed in $(( $(date +%s) - start )) s"
