#!/usr/bin/env bash
# The test command: installs what is missing, builds everything (host release, host debug with
# ASan + UBSan, the Cortex-M4F build of core) and runs every test offscreen.
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
export QT_QPA_PLATFORM=offscreen
jobs=$(nproc)

bash tools/setup.sh

echo "== host release: build and test"
cmake --preset host-release
cmake --build --preset host-release -j "$jobs"
ctest --preset host-release -j "$jobs"

echo "== host debug with AddressSanitizer + UndefinedBehaviorSanitizer: build and test"
cmake --preset host-debug
cmake --build --preset host-debug -j "$jobs"
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 ctest --preset host-debug -j "$jobs"

echo "== Cortex-M4F cross build of core/"
cmake --preset firmware
cmake --build --preset firmware -j "$jobs"
bash tools/check-device-lib.sh build/firmware/core/libmotorlab_core.a

if [ -x tools/fuzz.sh ]; then
  echo "== protocol decoder fuzzing (bounded)"
  bash tools/fuzz.sh "${MOTORLAB_FUZZ_SECONDS:-60}"
fi

echo "== all checks passed in $(( $(date +%s) - start )) s"
