#!/usr/bin/env bash
# Boots the QEMU firmware image with its host link (USART2) on a pseudo-terminal, for the
# desktop's "QEMU firmware" connection or motorlab-cli: QEMU prints
# "char device redirected to /dev/pts/N (label serial1)"; open that port at any baud rate.
#   tools/run-qemu.sh [IMAGE] [extra qemu args, e.g. -icount shift=7]
# Ctrl-C stops it. netduinoplus2 maps -serial N to USART(N+1): USART1 is unused (null).
set -euo pipefail
cd "$(dirname "$0")/.."
image=${1:-build/firmware/firmware/motorlab-fw-qemu.elf}
shift || true
[ -f "$image" ] || { echo "run-qemu: $image not found (cmake --preset firmware && cmake --build --preset firmware)" >&2; exit 1; }
exec qemu-system-arm -M netduinoplus2 -nographic -monitor none -kernel "$image" \
  -serial null -serial pty "$@"
