#!/usr/bin/env bash
# The main command: installs what is missing, builds, and starts the ground station (motorlab)
# on the simulated device. Without a display it runs the headless closed-loop demonstration
# (the paper's model under the paper's MPC) instead and says so.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
cmake --preset host-release >/dev/null
if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
  cmake --build --preset host-release --target motorlab -j "$(nproc)"
  exec ./build/host-release/ui/motorlab --connect sim "$@"
fi
echo "run: no display (DISPLAY/WAYLAND_DISPLAY unset): running the headless demonstration;" \
     "start build/host-release/ui/motorlab on a desktop for the GUI" >&2
cmake --build --preset host-release --target motorlab-demo -j "$(nproc)"
exec ./build/host-release/app/motorlab-demo "$@"
