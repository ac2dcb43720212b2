#!/usr/bin/env bash
# tools/check-layers.sh passes on the repository and fails, naming the file, on a tree with one
# back door per rule.
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
check="$here/tools/check-layers.sh"
bash "$check" "$here" >/dev/null || { echo "FAIL: the repository breaks the layer rule"; bash "$check" "$here"; exit 1; }

tree=$(mktemp -d)
trap 'rm -rf "$tree"' EXIT
mkdir -p "$tree"/{core/mpc,firmware/app,app/cli,ui/pages,cli}
echo '#include "core/mpc/mpc.hpp"' >"$tree/app/cli/ok.cpp"
echo '#include "ui/report/figures.hpp"' >"$tree/cli/main.cpp"  # cli/ may include both
bash "$check" "$tree" >/dev/null || { echo "FAIL: a clean tree is refused"; exit 1; }

fails() {  # fails FILE LINE: that one include must make the check fail and be named
  local file="$1" line="$2" out
  mkdir -p "$(dirname "$tree/$file")"
  echo "$line" >"$tree/$file"
  if out=$(bash "$check" "$tree"); then echo "FAIL: $file ($line) passed"; exit 1; fi
  grep -q "$file" <<<"$out" || { echo "FAIL: $file not named in: $out"; exit 1; }
  rm "$tree/$file"
}
fails app/cli/main.cpp '#include "ui/report/figures.hpp"'
fails ui/pages/control_page.cpp '#include "firmware/boards/host/host_board.hpp"'
fails ui/pages/x.cpp '  #  include "firmware/app/device.hpp"'
fails ui/pages/y.hpp '#include <QSerialPort>'
fails core/mpc/z.hpp '#include <QString>'
fails core/mpc/w.cpp '#include "app/link/device_link.hpp"'
fails core/mpc/v.cpp '#include "firmware/hal/board.hpp"'
fails firmware/app/u.cpp '#include "ui/theme.hpp"'
echo "test_check_layers: ok"
