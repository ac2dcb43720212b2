#!/usr/bin/env bash
# The main command: installs what is missing, builds, and starts the ground station (motorlab)
# on the simulated device. Without a display it runs the project's job headless instead: the
# paper replication on the simulated device (motorlab-cli replicate, ~1 min with the estimator
# comparison), which prints its summary table and the path of report.md (into MOTORLAB_RUN_DIR,
# default build/replication).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
cmake --preset host-release >/dev/null
if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  cmake --build --preset host-release --target motorlab -j "$(nproc)"
  exec ./build/host-release/ui/motorlab --connect sim "$@"
fi
out="${MOTORLAB_RUN_DIR:-build/replication}"
echo "run: no display (DISPLAY/WAYLAND_DISPLAY unset): replicating the paper on the simulated" \
     "device into $out; start build/host-release/ui/motorlab on a desktop for the GUI" >&2
cmake --build --preset host-release --target motorlab-cli -j "$(nproc)" >/dev/null
exec ./build/host-release/cli/motorlab-cli replicate --device sim --out "$out" "$@"
