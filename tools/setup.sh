#!/usr/bin/env bash
# Installs the Debian 12 packages MotorLab needs. Idempotent: installs only what is missing.
# Run as root (CI and the dev machines are root); with sudo otherwise.
set -euo pipefail

packages=(
  # host build
  cmake ninja-build ccache g++ pkg-config clang libclang-rt-14-dev clang-format clang-tidy
  libeigen3-dev libgtest-dev libgmock-dev libbenchmark-dev nlohmann-json3-dev
  # Qt6 desktop
  qt6-base-dev qt6-serialport-dev libqcustomplot-dev libgl-dev
  # firmware
  gcc-arm-none-eabi libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib binutils-arm-none-eabi
  qemu-system-arm
  # flashing the Discovery board (the Firmware page and motorlab-cli flash find them on PATH;
  # their udev rules give a logged-in user the ST-LINK and the DFU bootloader)
  stlink-tools openocd dfu-util
  # golden values, offscreen GUI checks
  python3 python3-numpy python3-scipy xvfb xauth imagemagick
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  exit 0
fi

echo "setup: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
