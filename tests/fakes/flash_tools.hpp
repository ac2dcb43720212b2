// Fake st-flash, openocd and dfu-util for the flasher's tests (app, ui and motorlab-cli): shell
// scripts that print what the real tools print (stlink-tools 1.7.0, OpenOCD 0.12.0, dfu-util
// 0.11 on Debian 12) for --version and for FAKE_MODE = success (unset), noprobe, wrongtarget,
// verifyfail or slow (st-flash sleeps 30 s after erasing, printing "fake pid N"), and exit with
// the real tool's status. dfu-util keeps its "flash" in flash.bin beside itself, so -U reads
// back what -D wrote (with one byte flipped for verifyfail).
#pragma once

#include <QDir>
#include <QFile>
#include <QString>

namespace motorlab::test {

// stlink-tools 1.7.0 "st-flash --reset write motorlab-fw-stm32f407.bin 0x08000000".
inline constexpr const char* kFakeStFlash = R"SH(#!/bin/sh
if [ "$1" = "--version" ]; then echo "v1.7.0"; exit 0; fi
echo "st-flash 1.7.0"
case "$FAKE_MODE" in
noprobe)
  echo "2026-01-01T10:00:00 WARN usb.c: Couldn't find any ST-Link devices" >&2
  exit 255 ;;
wrongtarget)
  echo "2026-01-01T10:00:00 INFO common.c: F1xx Medium-density: 20 KiB SRAM, 64 KiB flash in at least 1 KiB pages." >&2
  echo "2026-01-01T10:00:00 ERROR common.c: addr overruns flash" >&2
  exit 255 ;;
esac
echo "2026-01-01T10:00:00 INFO common.c: F4xx: 192 KiB SRAM, 1024 KiB flash in at least 16 KiB pages." >&2
echo "file $3 md5 checksum: 5b3c4a5a1e2f3d4c5b6a798897a6b5c4, stlink checksum: 0x0046e1a2"
echo "2026-01-01T10:00:00 INFO common.c: Attempting to write 43420 (0xa99c) bytes to stm32 address: 134217728 (0x8000000)" >&2
printf "EraseFlash - Sector:0x0 Size:0x4000 " ; echo "2026-01-01T10:00:00 INFO common.c: Flash page at addr: 0x08000000 erased" >&2
printf "EraseFlash - Sector:0x1 Size:0x4000 " ; echo "2026-01-01T10:00:00 INFO common.c: Flash page at addr: 0x08004000 erased" >&2
printf "EraseFlash - Sector:0x2 Size:0x4000 " ; echo "2026-01-01T10:00:01 INFO common.c: Flash page at addr: 0x08008000 erased" >&2
if [ "$FAKE_MODE" = slow ]; then echo "fake pid $$"; exec sleep 30; fi
echo "2026-01-01T10:00:01 INFO common.c: Finished erasing 3 pages of 16384 (0x4000) bytes" >&2
echo "2026-01-01T10:00:01 INFO common.c: Starting Flash write for F2/F4/F7/L4" >&2
echo "2026-01-01T10:00:01 INFO flash_loader.c: Successfully loaded flash loader in sram" >&2
echo "2026-01-01T10:00:01 INFO flash_loader.c: Clear DFSR" >&2
echo "2026-01-01T10:00:01 INFO common.c: enabling 32-bit flash writes" >&2
printf "\r  1/ 3 pages written"; printf "\r  2/ 3 pages written"; printf "\r  3/ 3 pages written"; echo
echo "2026-01-01T10:00:02 INFO common.c: Starting verification of write complete" >&2
if [ "$FAKE_MODE" = verifyfail ]; then
  echo "2026-01-01T10:00:02 ERROR common.c: Verification of flash failed at offset: 16384" >&2
  exit 255
fi
echo "2026-01-01T10:00:02 INFO common.c: Flash written and verified! jolly good!" >&2
)SH";

// OpenOCD 0.12.0 with interface/stlink.cfg and target/stm32f4x.cfg, "program ... verify reset
// exit".
inline constexpr const char* kFakeOpenOcd = R"SH(#!/bin/sh
cat >&2 <<'EOT'
Open On-Chip Debugger 0.12.0
Licensed under GNU GPL v2
For bug reports, read
	http://openocd.org/doc/doxygen/bugs.html
EOT
if [ "$1" = "--version" ]; then exit 0; fi
cat >&2 <<'EOT'
Info : auto-selecting first available session transport "hla_swd". To override use 'transport select <transport>'.
Info : The selected transport took over low-level target control. The results might differ compared to plain JTAG/SWD
EOT
case "$FAKE_MODE" in
noprobe)
  echo "Error: open failed" >&2
  exit 1 ;;
wrongtarget)
  echo "Info : clock speed 2000 kHz" >&2
  echo "Info : STLINK V2J39M27 (API v2) VID:PID 0483:3748" >&2
  echo "Info : Target voltage: 3.236220" >&2
  echo "Warn : UNEXPECTED idcode: 0x1ba01477" >&2
  echo "Error: expected 1 of 1: 0x4ba00477" >&2
  exit 1 ;;
esac
cat >&2 <<'EOT'
Info : clock speed 2000 kHz
Info : STLINK V2J39M27 (API v2) VID:PID 0483:3748
Info : Target voltage: 2.885092
Info : [stm32f4x.cpu] Cortex-M4 r0p1 processor detected
Info : [stm32f4x.cpu] target has 6 breakpoints, 4 watchpoints
Info : starting gdb server for stm32f4x.cpu on 3333
Info : Listening on port 3333 for gdb connections
[stm32f4x.cpu] halted due to debug-request, current mode: Thread 
xPSR: 0x01000000 pc: 0x080001c8 msp: 0x20001800
** Programming Started **
Info : device id = 0x10076413
Info : flash size = 1024 KiB
** Programming Finished **
** Verify Started **
EOT
if [ "$FAKE_MODE" = verifyfail ]; then
  echo "Error: checksum mismatch - attempting binary compare" >&2
  echo "diff 0 address 0x08004000. Was 0xff instead of 0x2d" >&2
  echo "** Verify Failed **" >&2
  echo "shutdown command invoked" >&2
  exit 1
fi
echo "** Verified OK **" >&2
echo "** Resetting Target **" >&2
echo "shutdown command invoked" >&2
)SH";

// dfu-util 0.11 against the STM32F4 ROM bootloader.
inline constexpr const char* kFakeDfuUtil = R"SH(#!/bin/sh
here=$(dirname "$0")
cat <<'EOT'
dfu-util 0.11

Copyright 2005-2009 Weston Schmidt, Harald Welte and OpenMoko Inc.
Copyright 2010-2021 Tormod Volden and Stefan Schmidt
This program is Free Software and has ABSOLUTELY NO WARRANTY
Please report bugs to http://sourceforge.net/p/dfu-util/tickets/

EOT
if [ "$1" = "--version" ]; then exit 0; fi
if [ "$FAKE_MODE" = noprobe ]; then
  echo "dfu-util: No DFU capable USB device available" >&2
  exit 74
fi
cat <<'EOT'
Opening DFU capable USB device...
Device ID 0483:df11
Device DFU version 011a
Claiming USB DFU Interface...
Setting Alternate Interface #0 ...
Determining device status...
DFU state(2) = dfuIDLE, status(0) = No error condition is present
DFU mode device DFU version 011a
Device returned transfer size 2048
DfuSe interface name: "Internal Flash  "
EOT
while [ $# -gt 0 ]; do
  case "$1" in
  -D) file=$2; mode=download; shift ;;
  -U) file=$2; mode=upload; shift ;;
  esac
  shift
done
if [ "$mode" = download ]; then
  if [ "$FAKE_MODE" = wrongtarget ]; then
    echo "dfu-util: Last page at 0x0800a99b is not writeable" >&2
    exit 74
  fi
  size=$(wc -c < "$file")
  echo "Downloading element to address = 0x08000000, size = $size"
  printf "Erase   \t[=========                ]  36%%        16384 bytes\r"
  printf "Erase   \t[=========================] 100%%        $size bytes\n"
  echo "Erase    done."
  printf "Download\t[============             ]  48%%        20480 bytes\r"
  printf "Download\t[=========================] 100%%        $size bytes\n"
  echo "Download done."
  echo "File downloaded successfully"
  cp "$file" "$here/flash.bin"
else
  echo "Opening DFU capable USB device..."
  printf "Upload  \t[=========================] 100%%        43420 bytes\n"
  echo "Upload done."
  cp "$here/flash.bin" "$file"
  if [ "$FAKE_MODE" = verifyfail ]; then printf '\377' | dd of="$file" bs=1 seek=100 conv=notrunc 2>/dev/null; fi
fi
)SH";

// Writes the fake `name` (st-flash, openocd or dfu-util) into dir as an executable.
inline bool writeFakeFlashTool(const QString& dir, const QString& name) {
  const char* script = name == QLatin1String("st-flash")   ? kFakeStFlash
                       : name == QLatin1String("openocd")  ? kFakeOpenOcd
                       : name == QLatin1String("dfu-util") ? kFakeDfuUtil
                                                           : nullptr;
  QFile f(QDir(dir).filePath(name));
  if (script == nullptr || !f.open(QIODevice::WriteOnly | QIODevice::Truncate)) return false;
  f.write(script);
  f.close();
  return f.setPermissions(QFile::ReadOwner | QFile::WriteOwner | QFile::ExeOwner);
}

}  // namespace motorlab::test
