#!/bin/sh
# Side by side on the EMPS data: GNU Octave's n4sid (control package) and MotorLab's
# identification, same data, one run; prints time and validation fit for both.
# Not part of the default test command. Skips (exit 0) when Octave or its control package
# is absent.
#   tools/compare_octave_n4sid.sh [BUILD_DIR]     (default build/ident; builds ident_compare)
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
build=${1:-${BUILD_DIR:-$root/build/ident}}
data="$root/tests/data/emps"

if ! command -v octave-cli >/dev/null 2>&1; then
  echo "compare_octave_n4sid: octave-cli not found (apt-get install octave octave-control); skipping"
  exit 0
fi
if ! octave-cli -q --eval "pkg load control" >/dev/null 2>&1; then
  echo "compare_octave_n4sid: the Octave control package is not installed (octave-control); skipping"
  exit 0
fi
if [ ! -x "$build/tests/bench/ident/ident_compare" ]; then
  ninja -C "$build" ident_compare >/dev/null
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT INT TERM

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "octave: $(octave-cli --version 2>/dev/null | head -n1); control $(octave-cli -q --eval 'pkg load control; p = pkg("describe", "control"); disp(p{1}.version)' 2>/dev/null)"
"$build/tests/bench/ident/ident_compare" "$data" "$tmp"
# (Octave 7.3 prints a spurious 'ignoring const execution_exception' line at exit: filtered.)
octave-cli -q "$here/compare_octave_n4sid.m" "$data" "$tmp" 2>&1 | grep -v 'execution_exception'
