#!/usr/bin/env bash
# The main command: installs what is missing, builds and runs the headless closed-loop
# demonstration (the paper's model under the paper's MPC; the GUI replaces it later).
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
cmake --preset host-release >/dev/null
cmake --build --preset host-release --target motorlab-demo -j "$(nproc)"
exec ./build/host-release/app/motorlab-demo "$@"
