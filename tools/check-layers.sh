#!/usr/bin/env bash
# The layer rule of DESIGN.md, checked on every #include: arrows point only down.
#   core/      nothing from app/, ui/, firmware/ or Qt
#   firmware/  nothing from app/, ui/ or Qt
#   app/       nothing from ui/
#   ui/        nothing from firmware/ (it reaches the device through app/) and no QSerialPort
# cli/ (motorlab-cli) links app/ and ui/report and may include both. Prints each offending line
# and exits 1; usage: tools/check-layers.sh [ROOT] (default: the repository).
set -euo pipefail
root="${1:-$(cd "$(dirname "$0")/.." && pwd)}"
status=0

# check DIR REGEX WHY: any #include in DIR's C/C++ sources matching REGEX breaks the rule.
check() {
  local dir="$1" pattern="$2" why="$3" hits
  [ -d "$root/$dir" ] || return 0
  hits=$(grep -rnE --include='*.cpp' --include='*.hpp' --include='*.h' --include='*.c' \
           "^[[:space:]]*#[[:space:]]*include[[:space:]]*[<\"]($pattern)" "$root/$dir" || true)
  if [ -n "$hits" ]; then
    echo "check-layers: $dir/ must not include $why:"
    echo "${hits//$root\//}"
    status=1
  fi
}

check core 'app/|ui/|firmware/|Q[A-Za-z]+(>|/)|qcustomplot' "app/, ui/, firmware/ or Qt"
check firmware 'app/|ui/|Q[A-Za-z]+(>|/)' "app/, ui/ or Qt"
check app 'ui/|QtWidgets|QWidget|qcustomplot' "ui/ or widgets"
check ui 'firmware/|QSerialPort|QtSerialPort' "firmware/ (ui reaches the device through app/) or QSerialPort"

if [ "$status" -eq 0 ]; then
  echo "check-layers: every include points down (core, firmware, app, ui)"
fi
exit "$status"
