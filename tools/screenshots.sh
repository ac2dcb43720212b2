#!/usr/bin/env bash
# Screenshots of every page of motorlab under Xvfb at 1280x800 and 1920x1080, in the light and
# the dark palette, after `motorlab --demo` has played the whole workflow on the simulated
# device (experiments, fit, MPC design and upload, a 2 m step and a 2 m sine), so every page has
# content.
#   tools/screenshots.sh [OUTDIR] [BUILD_DIR]     (defaults: build/screenshots, build/host-release)
# The window grabs itself (QWidget::grab, motorlab --screenshot), so no window manager is needed.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-build/screenshots}"
build="${2:-build/host-release}"
exe="$build/ui/motorlab"
[ -x "$exe" ] || { echo "screenshots: $exe not built (ninja -C $build motorlab)" >&2; exit 1; }
command -v xvfb-run >/dev/null || { echo "screenshots: xvfb-run missing (apt-get install xvfb xauth)" >&2; exit 1; }
mkdir -p "$out"
# A throw-away settings location, so the screenshots do not depend on (or change) the user's.
# The same for the demo's session folders.
export XDG_CONFIG_HOME MOTORLAB_SESSION_ROOT
XDG_CONFIG_HOME="$(mktemp -d)"
MOTORLAB_SESSION_ROOT="$(mktemp -d)"
trap 'rm -rf "$XDG_CONFIG_HOME" "$MOTORLAB_SESSION_ROOT"' EXIT
for size in 1280x800 1920x1080; do
  for theme in light dark; do
    xvfb-run -a -s "-screen 0 ${size}x24" \
      "$exe" --connect sim --sim-speed 10 --demo --demo-pause 200 --size "$size" --theme "$theme" \
             --screenshot "$out" --screenshot-delay 1000
  done
done
ls -1 "$out"/*.png
