#!/usr/bin/env bash
# Checks the Cortex-M4F build of core/: prints its size and fails if it pulls in the heap,
# C++ exceptions or soft-float double helpers (the M4F has a single-precision FPU only).
set -euo pipefail
lib=${1:-build/firmware/core/libmotorlab_core.a}
[ -f "$lib" ] || { echo "check-device-lib: $lib not found (build the firmware preset first)" >&2; exit 1; }

echo "== core/ for Cortex-M4F: $lib"
arm-none-eabi-size -t "$lib"

bad=$(arm-none-eabi-nm -u "$lib" | awk '{print $2}' |
      grep -E '^(malloc|free|calloc|realloc|_Znw|_Zna|__cxa_allocate_exception|__cxa_throw|_Unwind_|__aeabi_d|__aeabi_[fl]2d|__aeabi_d2)|^(sin|cos|tan|exp|log|log10|sqrt|pow|fmax|fmin|floor|ceil|round|lround|fabs|atan2|fmod)$' |
      sort -u || true)
if [ -n "$bad" ]; then
  echo "check-device-lib: forbidden symbols referenced by the device build of core/:" >&2
  echo "$bad" >&2
  exit 1
fi
echo "check-device-lib: no heap, no exceptions, no double-precision helpers or libm calls"
