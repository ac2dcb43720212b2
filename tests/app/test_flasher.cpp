// Flasher against fake st-flash, openocd and dfu-util: shell scripts this test writes into a
// temporary directory put first on PATH. Each prints what the real tool prints (stlink-tools
// 1.7.0, OpenOCD 0.12.0, dfu-util 0.11 on Debian 12) for FAKE_MODE = success, noprobe,
// wrongtarget or verifyfail, and exits with the real tool's status. The test checks the
// command lines, the progress parsed from the output, and the messages.
#include <QDir>
#include <QFile>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>

#include "app/flash/flasher.hpp"

using motorlab::app::Flasher;
using motorlab::app::FlashError;
using motorlab::app::FlashRequest;
using motorlab::app::FlashTool;

namespace {

// stlink-tools 1.7.0 "st-flash --reset write motorlab-fw-stm32f407.bin 0x08000000".
const char* kStFlash = R"SH(#!/bin/sh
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
const char* kOpenOcd = R"SH(#!/bin/sh
cat >&2 <<'EOT'
Open On-Chip Debugger 0.12.0
Licensed under GNU GPL v2
For bug reports, read
	http://openocd.org/doc/doxygen/bugs.html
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

// dfu-util 0.11 against the STM32F4 ROM bootloader; -D stores the image in the fake's "flash"
// (a file next to it), -U reads it back (with one byte flipped for verifyfail).
const char* kDfuUtil = R"SH(#!/bin/sh
here=$(dirname "$0")
cat <<'EOT'
dfu-util 0.11

Copyright 2005-2009 Weston Schmidt, Harald Welte and OpenMoko Inc.
Copyright 2010-2021 Tormod Volden and Stefan Schmidt
This program is Free Software and has ABSOLUTELY NO WARRANTY
Please report bugs to http://sourceforge.net/p/dfu-util/tickets/

EOT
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

}  // namespace

class TestFlasher : public QObject {
  Q_OBJECT

  QTemporaryDir bin_;
  QString image_;
  QByteArray oldPath_;

  void writeTool(const QString& name, const char* script) {
    QFile f(bin_.filePath(name));
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write(script);
    f.close();
    QVERIFY(f.setPermissions(QFile::ReadOwner | QFile::WriteOwner | QFile::ExeOwner));
  }

  struct Run {
    bool ok = false;
    QString message;
    QList<int> percents;
    QStringList stages;
  };
  Run run(FlashTool tool, const char* mode, const QString& image, bool verify = true) {
    qputenv("FAKE_MODE", mode);
    Flasher f;
    Run r;
    connect(&f, &Flasher::progress, this, [&](int p, const QString& s) {
      r.percents << p;
      r.stages << s;
    });
    QSignalSpy done(&f, &Flasher::finished);
    FlashRequest req;
    req.tool = tool;
    req.image = image;
    req.verify = verify;
    if (!f.start(req)) {
      r.message = f.errorString();
      return r;
    }
    if (!done.wait(10000)) {
      r.message = QStringLiteral("timeout");
      return r;
    }
    r.ok = done.first().at(0).toBool();
    r.message = done.first().at(1).toString();
    commands_ = f.commands();
    return r;
  }
  QStringList commands_;

  static bool nonDecreasing(const QList<int>& p) {
    for (int i = 1; i < p.size(); ++i) {
      if (p[i] < p[i - 1]) return false;
    }
    return true;
  }

 private slots:
  void initTestCase() {
    QVERIFY(bin_.isValid());
    writeTool("st-flash", kStFlash);
    writeTool("openocd", kOpenOcd);
    writeTool("dfu-util", kDfuUtil);
    image_ = bin_.filePath("motorlab-fw-stm32f407.bin");
    QFile img(image_);
    QVERIFY(img.open(QIODevice::WriteOnly));
    QByteArray bytes(43420, '\0');
    for (int i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 31 + 7);
    img.write(bytes);
    img.close();
    oldPath_ = qgetenv("PATH");
    qputenv("PATH", bin_.path().toLocal8Bit() + ":" + oldPath_);
  }
  void cleanupTestCase() { qputenv("PATH", oldPath_); }

  void stFlashSuccess() {
    const Run r = run(FlashTool::kStFlash, "success", image_);
    QVERIFY2(r.ok, qPrintable(r.message));
    QCOMPARE(commands_.size(), 1);
    QCOMPARE(commands_[0], QStringLiteral("st-flash --reset write %1 0x08000000").arg(image_));
    QVERIFY(r.stages.contains("erasing"));
    QVERIFY(r.stages.contains("writing"));
    QVERIFY(r.stages.contains("verifying"));
    QVERIFY(r.percents.contains(35 + 55 * 2 / 3));  // "2/ 3 pages written", split off by \r
    QVERIFY(nonDecreasing(r.percents));
    QCOMPARE(r.percents.back(), 100);
    QCOMPARE(r.message, QStringLiteral("flashed and verified; the board was reset"));
  }
  void stFlashNoProbe() {
    const Run r = run(FlashTool::kStFlash, "noprobe", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith("no ST-LINK probe found"), qPrintable(r.message));
    QVERIFY(r.message.contains("Couldn't find any ST-Link devices"));
  }
  void stFlashWrongTarget() {
    const Run r = run(FlashTool::kStFlash, "wrongtarget", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.contains("not an STM32F407"), qPrintable(r.message));
    QVERIFY(r.message.contains("F1xx Medium-density"));
  }
  void stFlashVerifyFailure() {
    const Run r = run(FlashTool::kStFlash, "verifyfail", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith("verification failed"), qPrintable(r.message));
    QVERIFY(r.message.contains("offset: 16384"));
  }

  void openOcdSuccess() {
    const Run r = run(FlashTool::kOpenOcd, "success", image_);
    QVERIFY2(r.ok, qPrintable(r.message));
    QCOMPARE(commands_[0], QStringLiteral("openocd -f interface/stlink.cfg -f target/stm32f4x.cfg "
                                          "-c program {%1} 0x08000000 verify reset exit")
                               .arg(image_));
    QCOMPARE(r.stages, QStringList({"connected", "writing", "written", "verifying", "verified",
                                    "resetting", "done"}));
    QCOMPARE(r.percents, QList<int>({5, 10, 70, 75, 95, 98, 100}));
  }
  void openOcdNoProbe() {
    const Run r = run(FlashTool::kOpenOcd, "noprobe", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith("no ST-LINK probe found"), qPrintable(r.message));
    QVERIFY(r.message.contains("open failed"));
  }
  void openOcdWrongTarget() {
    const Run r = run(FlashTool::kOpenOcd, "wrongtarget", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.contains("not an STM32F407"), qPrintable(r.message));
    QVERIFY(r.message.contains("UNEXPECTED idcode: 0x1ba01477"));
  }
  void openOcdVerifyFailure() {
    const Run r = run(FlashTool::kOpenOcd, "verifyfail", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith("verification failed"), qPrintable(r.message));
    QVERIFY(r.message.contains("checksum mismatch"));  // the first line that told
  }

  void dfuSuccessDownloadsThenReadsBack() {
    const Run r = run(FlashTool::kDfuUtil, "success", image_);
    QVERIFY2(r.ok, qPrintable(r.message));
    QCOMPARE(commands_.size(), 2);
    QCOMPARE(commands_[0],
             QStringLiteral("dfu-util -a 0 -d 0483:df11 -s 0x08000000 -D %1").arg(image_));
    QVERIFY(commands_[1].startsWith("dfu-util -a 0 -d 0483:df11 -s 0x08000000:43420 -U "));
    QVERIFY(r.percents.contains(36 * 30 / 100 * 80 / 100));  // "Erase ... 36%" before its \r
    QVERIFY(r.stages.contains("reading back"));
    QVERIFY(nonDecreasing(r.percents));
    QCOMPARE(r.percents.back(), 100);
    QCOMPARE(r.message,
             QStringLiteral("flashed and verified; set BOOT0 low and press RESET to run it"));
  }
  void dfuNoDevice() {
    const Run r = run(FlashTool::kDfuUtil, "noprobe", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith("no STM32 in DFU mode"), qPrintable(r.message));
    QVERIFY(r.message.contains("BOOT0"));
  }
  void dfuWrongTarget() {
    const Run r = run(FlashTool::kDfuUtil, "wrongtarget", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.contains("not an STM32F407"), qPrintable(r.message));
  }
  void dfuVerifyFailureFindsTheAddress() {
    const Run r = run(FlashTool::kDfuUtil, "verifyfail", image_);
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith("verification failed"), qPrintable(r.message));
    QVERIFY2(r.message.contains("first difference at 0x08000064"), qPrintable(r.message));
  }

  void refusesWhatCannotWork() {
    Flasher f;
    FlashRequest req;
    req.tool = FlashTool::kStFlash;
    req.image = bin_.filePath("missing.bin");
    QVERIFY(!f.start(req));
    QCOMPARE(f.error(), FlashError::kImageMissing);
    req.image = bin_.filePath("motorlab-fw-stm32f407.elf");
    QFile(req.image).open(QIODevice::WriteOnly) && QFile(req.image).resize(16);
    QVERIFY(!f.start(req));
    QVERIFY2(f.errorString().contains("raw binaries"), qPrintable(f.errorString()));
    qputenv("PATH", "/nonexistent");
    req.image = image_;
    QVERIFY(!f.start(req));
    qputenv("PATH", bin_.path().toLocal8Bit() + ":" + oldPath_);
    QCOMPARE(f.error(), FlashError::kToolMissing);
    QVERIFY2(f.errorString().contains("apt install stlink-tools"), qPrintable(f.errorString()));
  }
};

QTEST_GUILESS_MAIN(TestFlasher)
#include "test_flasher.moc"
