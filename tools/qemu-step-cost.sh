#!/usr/bin/env bash
# The control step's cost on the Cortex-M4 code, measured in QEMU: boots the QEMU image under
# -icount shift=7 (the virtual clock advances 128 ns per guest instruction, so the firmware's
# solveTimeUs x 1000 / 128 = instructions per control step), identifies a model on the
# simulated device, then runs a 2 m step on the QEMU firmware unconstrained and with
# u in +-20 %, du in +-2 %/sample, and prints both runs' solve-time figures. Then the QP's cost
# per Hildreth iteration at the device's largest problem (tests/bench/firmware/qemu_qp_cost.cpp,
# under -icount shift=0): the figures behind the device's iteration cap.
#   tools/qemu-step-cost.sh [BUILD_DIR=build/host-release] [IMAGE]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/host-release}
image=${2:-build/firmware/firmware/motorlab-fw-qemu.elf}
cli="$build/cli/motorlab-cli"
for f in "$cli" "$image"; do [ -f "$f" ] || { echo "qemu-step-cost: $f not found" >&2; exit 1; }; done
work=$(mktemp -d)
trap 'kill "${qpid:-0}" 2>/dev/null || true; rm -rf "$work"' EXIT

"$cli" experiment --device sim --out "$work/est.csv" --duration 60 >/dev/null 2>&1
"$cli" identify --data "$work/est.csv" --out "$work/model.json" >/dev/null 2>&1

run() {  # label, extra track options...
  local label=$1; shift
  qemu-system-arm -M netduinoplus2 -nographic -monitor none -kernel "$image" \
    -serial null -serial pty -icount shift=7 >"$work/qemu.log" 2>&1 &
  qpid=$!
  local pty=""
  for _ in $(seq 100); do
    pty=$(grep -o '/dev/pts/[0-9]*' "$work/qemu.log" | head -1 || true)
    [ -n "$pty" ] && break
    sleep 0.1
  done
  local json
  json=$("$cli" --json track --device "$pty" --model "$work/model.json" --out "$work/$label.csv" \
         --duration 8 "$@" 2>/dev/null)
  kill "$qpid"; wait "$qpid" 2>/dev/null || true
  python3 - "$label" "$json" <<'PY'
import json, sys
m = json.loads(sys.argv[2])
ins = lambda us: us * 1000 / 128
print(f"{sys.argv[1]:>13}: solveTimeUs mean {m['solve_time_us_mean']:.0f} max {m['solve_time_us_max']:.0f}"
      f" -> {ins(m['solve_time_us_mean']):.0f} / {ins(m['solve_time_us_max']):.0f} instructions"
      f" = {ins(m['solve_time_us_mean'])/168:.1f} / {ins(m['solve_time_us_max'])/168:.1f} us at 168 MHz, 1 CPI;"
      f" QP sweeps max {m['qp_iterations_max']:.0f}")
PY
}
run unconstrained
run constrained --umin -20 --umax 20 --du 2
"$build/tests/bench/firmware/qemu_qp_cost" "$image" 5 20 40 80
