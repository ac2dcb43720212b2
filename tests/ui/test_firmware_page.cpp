// The Firmware page offscreen against fake st-flash, openocd and dfu-util: shell scripts this
// test writes into a temporary directory that is all of PATH (with the few coreutils they call
// linked beside them, so a real tool installed on the machine cannot answer instead). They
// print what the real tools print (stlink-tools 1.7.0, OpenOCD 0.12.0, dfu-util 0.11) for
// --version and for FAKE_MODE = success, noprobe, wrongtarget, verifyfail or slow.
// GIVEN the page over a LinkManager
// WHEN  the tools are detected and Flash is clicked
// THEN  the tool list says what is on PATH with versions; the progress bar reaches 100 % on
//       success; each failure shows its message; a serial link to the board is closed first.
#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QElapsedTimer>
#include <QFile>
#include <QFileInfo>
#include <QLabel>
#include <QPlainTextEdit>
#include <QProcess>
#include <QProgressBar>
#include <QPushButton>
#include <QRegularExpression>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>
#include <memory>

#include "ui/connect/link_manager.hpp"
#include "ui/pages/firmware_page.hpp"
#include "ui_test_util.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::FlashTool;
using motorlab::ui::FirmwarePage;
using motorlab::ui::LinkManager;
using motorlab::test::find;

namespace {

const char* kStFlash = R"SH(#!/bin/sh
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
echo "2026-01-01T10:00:00 INFO common.c: Attempting to write 43420 (0xa99c) bytes to stm32 address: 134217728 (0x8000000)" >&2
printf "EraseFlash - Sector:0x0 Size:0x4000 " ; echo "2026-01-01T10:00:00 INFO common.c: Flash page at addr: 0x08000000 erased" >&2
printf "EraseFlash - Sector:0x1 Size:0x4000 " ; echo "2026-01-01T10:00:00 INFO common.c: Flash page at addr: 0x08004000 erased" >&2
printf "EraseFlash - Sector:0x2 Size:0x4000 " ; echo "2026-01-01T10:00:01 INFO common.c: Flash page at addr: 0x08008000 erased" >&2
if [ "$FAKE_MODE" = slow ]; then echo "fake pid $$"; exec sleep 30; fi
echo "2026-01-01T10:00:01 INFO common.c: Starting Flash write for F2/F4/F7/L4" >&2
printf "\r  1/ 3 pages written"; printf "\r  2/ 3 pages written"; printf "\r  3/ 3 pages written"; echo
echo "2026-01-01T10:00:02 INFO common.c: Starting verification of write complete" >&2
if [ "$FAKE_MODE" = verifyfail ]; then
  echo "2026-01-01T10:00:02 ERROR common.c: Verification of flash failed at offset: 16384" >&2
  exit 255
fi
echo "2026-01-01T10:00:02 INFO common.c: Flash written and verified! jolly good!" >&2
)SH";

const char* kOpenOcd = R"SH(#!/bin/sh
cat >&2 <<'EOT'
Open On-Chip Debugger 0.12.0
Licensed under GNU GPL v2
For bug reports, read
	http://openocd.org/doc/doxygen/bugs.html
EOT
if [ "$1" = "--version" ]; then exit 0; fi
echo 'Info : auto-selecting first available session transport "hla_swd". To override use '"'"'transport select <transport>'"'"'.' >&2
case "$FAKE_MODE" in
noprobe)
  echo "Error: open failed" >&2
  exit 1 ;;
wrongtarget)
  echo "Info : STLINK V2J39M27 (API v2) VID:PID 0483:3748" >&2
  echo "Warn : UNEXPECTED idcode: 0x1ba01477" >&2
  echo "Error: expected 1 of 1: 0x4ba00477" >&2
  exit 1 ;;
esac
cat >&2 <<'EOT'
Info : STLINK V2J39M27 (API v2) VID:PID 0483:3748
Info : Target voltage: 2.885092
Info : [stm32f4x.cpu] Cortex-M4 r0p1 processor detected
** Programming Started **
Info : flash size = 1024 KiB
** Programming Finished **
** Verify Started **
EOT
if [ "$FAKE_MODE" = verifyfail ]; then
  echo "Error: checksum mismatch - attempting binary compare" >&2
  echo "** Verify Failed **" >&2
  exit 1
fi
echo "** Verified OK **" >&2
echo "** Resetting Target **" >&2
echo "shutdown command invoked" >&2
)SH";

// -D stores the image in the fake's "flash" (a file next to it), -U reads it back (with one
// byte flipped for verifyfail).
const char* kDfuUtil = R"SH(#!/bin/sh
here=$(dirname "$0")
echo "dfu-util 0.11"
echo
echo "Copyright 2005-2009 Weston Schmidt, Harald Welte and OpenMoko Inc."
echo "Copyright 2010-2021 Tormod Volden and Stefan Schmidt"
if [ "$1" = "--version" ]; then exit 0; fi
if [ "$FAKE_MODE" = noprobe ]; then
  echo "dfu-util: No DFU capable USB device available" >&2
  exit 74
fi
echo "Opening DFU capable USB device..."
echo "Device ID 0483:df11"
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
  printf "Erase   \t[=========                ]  36%%        16384 bytes\r"
  printf "Erase   \t[=========================] 100%%        $size bytes\n"
  printf "Download\t[============             ]  48%%        20480 bytes\r"
  printf "Download\t[=========================] 100%%        $size bytes\n"
  echo "File downloaded successfully"
  cp "$file" "$here/flash.bin"
else
  printf "Upload  \t[=========================] 100%%        43420 bytes\n"
  cp "$here/flash.bin" "$file"
  if [ "$FAKE_MODE" = verifyfail ]; then printf '\377' | dd of="$file" bs=1 seek=100 conv=notrunc 2>/dev/null; fi
fi
)SH";

bool itemEnabled(QComboBox* combo, int row) {
  return combo->model()->flags(combo->model()->index(row, 0)).testFlag(Qt::ItemIsEnabled);
}

}  // namespace

class TestFirmwarePage : public QObject {
  Q_OBJECT

  QTemporaryDir dir_;
  QString tools_;   // the fakes: all of PATH with coreutils_
  QString images_;  // MOTORLAB_FIRMWARE_DIR
  QString bin_, elf_;
  QByteArray oldPath_;

  void writeTool(const QString& name, const char* script) {
    QFile f(QDir(tools_).filePath(name));
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write(script);
    f.close();
    QVERIFY(f.setPermissions(QFile::ReadOwner | QFile::WriteOwner | QFile::ExeOwner));
  }
  void installAllTools() {
    writeTool("st-flash", kStFlash);
    writeTool("openocd", kOpenOcd);
    writeTool("dfu-util", kDfuUtil);
  }
  static void waitDetected(FirmwarePage& page) {
    QTRY_VERIFY_WITH_TIMEOUT(!page.isDetecting(), 5000);
  }

  struct Result {
    bool ok = false;
    QString message;
    QList<int> bar;  // every value the progress bar showed
  };
  // Clicks Flash and waits for the end, recording the progress bar.
  Result flash(FirmwarePage& page, const char* mode) {
    qputenv("FAKE_MODE", mode);
    Result r;
    auto* bar = find<QProgressBar>(page, "flashProgress");
    connect(bar, &QProgressBar::valueChanged, this, [&r](int v) { r.bar << v; });
    QSignalSpy done(&page, &FirmwarePage::flashFinished);
    QTest::mouseClick(find<QPushButton>(page, "flashButton"), Qt::LeftButton);
    if (!page.isFlashing() || !done.wait(10000)) {
      r.message = find<QLabel>(page, "flashStatus")->text();
      bar->disconnect(this);
      return r;
    }
    bar->disconnect(this);
    r.ok = done.first().at(0).toBool();
    r.message = done.first().at(1).toString();
    return r;
  }
  static bool nonDecreasing(const QList<int>& p) {
    for (int i = 1; i < p.size(); ++i) {
      if (p[i] < p[i - 1]) return false;
    }
    return true;
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    tools_ = dir_.filePath("bin");
    images_ = dir_.filePath("firmware");
    QVERIFY(QDir().mkpath(tools_));
    QVERIFY(QDir().mkpath(images_));
    for (const char* util : {"cat", "sleep", "dirname", "wc", "cp", "dd"}) {
      const QString real = QStandardPaths::findExecutable(QString::fromLatin1(util));
      QVERIFY2(!real.isEmpty(), util);
      QVERIFY(QFile::link(real, QDir(tools_).filePath(QString::fromLatin1(util))));
    }
    bin_ = QDir(images_).filePath(FirmwarePage::kBoardImageBin);
    elf_ = QDir(images_).filePath(FirmwarePage::kBoardImageElf);
    QByteArray bytes(43420, '\0');
    for (int i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 31 + 7);
    for (const QString& path : {bin_, elf_}) {
      QFile f(path);
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write(bytes);
    }
    oldPath_ = qgetenv("PATH");
    qputenv("PATH", tools_.toLocal8Bit());
    qputenv("MOTORLAB_FIRMWARE_DIR", images_.toLocal8Bit());
  }
  void cleanupTestCase() { qputenv("PATH", oldPath_); }
  void init() {
    for (const char* t : {"st-flash", "openocd", "dfu-util"})
      QFile::remove(QDir(tools_).filePath(t));
  }

  void bundledImagesComeFirstFromTheFirmwareDir() {
    QCOMPARE(motorlab::ui::firmwareImageDirs().value(0), QDir(images_).absolutePath());
    QCOMPARE(motorlab::ui::findFirmwareImage(FirmwarePage::kBoardImageBin), bin_);
    LinkManager links;
    FirmwarePage page(links);
    auto* images = find<QComboBox>(page, "imageCombo");
    QVERIFY(images->count() >= 2);
    QCOMPARE(images->itemData(0).toString(), bin_);
    QCOMPARE(images->itemData(1).toString(), elf_);
    QCOMPARE(page.imagePath(), bin_);
    QVERIFY2(find<QLabel>(page, "imageInfo")->text().contains("42.4 KiB"),
             qPrintable(find<QLabel>(page, "imageInfo")->text()));
    // A chosen file joins the list and survives a refresh.
    const QString other = dir_.filePath("other.bin");
    QVERIFY(QFile::copy(bin_, other));
    page.setImagePath(other);
    page.refreshImages();
    QCOMPARE(page.imagePath(), other);
    QVERIFY(images->currentText().contains("chosen file"));
  }

  void detectionListsWhatIsOnPathWithVersions() {
    writeTool("st-flash", kStFlash);
    writeTool("dfu-util", kDfuUtil);
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    auto* tools = find<QComboBox>(page, "toolCombo");
    QCOMPARE(page.toolStatus(FlashTool::kStFlash).version, QStringLiteral("1.7.0"));
    QCOMPARE(page.toolStatus(FlashTool::kStFlash).path, QDir(tools_).filePath("st-flash"));
    QCOMPARE(page.toolStatus(FlashTool::kDfuUtil).version, QStringLiteral("0.11"));
    QVERIFY(page.toolStatus(FlashTool::kOpenOcd).path.isEmpty());
    QCOMPARE(tools->itemText(0), QStringLiteral("st-flash 1.7.0 — ST-LINK over SWD"));
    QVERIFY2(tools->itemText(1).startsWith("openocd — not installed"),
             qPrintable(tools->itemText(1)));
    QVERIFY(!itemEnabled(tools, 1));
    QVERIFY(tools->itemData(1, Qt::ToolTipRole).toString().contains("apt install openocd"));
    QVERIFY(itemEnabled(tools, 0));
    QVERIFY(itemEnabled(tools, 2));
    QCOMPARE(page.currentTool(), FlashTool::kStFlash);  // the default when it is there
    QVERIFY(!page.selectTool(FlashTool::kOpenOcd));

    // openocd installed later: Detect finds it.
    writeTool("openocd", kOpenOcd);
    QSignalSpy detected(&page, &FirmwarePage::toolsDetected);
    QTest::mouseClick(find<QPushButton>(page, "detectToolsButton"), Qt::LeftButton);
    waitDetected(page);
    QCOMPARE(detected.count(), 1);
    QCOMPARE(page.toolStatus(FlashTool::kOpenOcd).version, QStringLiteral("0.12.0"));
    QVERIFY(itemEnabled(tools, 1));
    QVERIFY(page.selectTool(FlashTool::kOpenOcd));
  }

  void noToolAtAllSaysWhatToInstall() {
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(find<QLabel>(page, "toolInfo")->text().contains("apt install stlink-tools"));
    QVERIFY(!find<QPushButton>(page, "flashButton")->isEnabled());
    QString error;
    QVERIFY(!page.startFlash(&error));
    QCOMPARE(error,
             QStringLiteral("st-flash not found on PATH (Debian: apt install stlink-tools)"));
    QVERIFY(find<QLabel>(page, "flashStatus")->text().endsWith(error));
  }

  void stFlashSuccessReachesHundredPercent() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(page.selectTool(FlashTool::kStFlash));
    QVERIFY(find<QCheckBox>(page, "verifyCheck")->isChecked());
    QVERIFY(!find<QCheckBox>(page, "verifyCheck")->isEnabled());  // st-flash always verifies
    const Result r = flash(page, "success");
    QVERIFY2(r.ok, qPrintable(r.message));
    QCOMPARE(r.message, QStringLiteral("flashed and verified; the board was reset"));
    QCOMPARE(find<QProgressBar>(page, "flashProgress")->value(), 100);
    QCOMPARE(find<QProgressBar>(page, "flashProgress")->text(), QStringLiteral("100 % · done"));
    QVERIFY2(r.bar.contains(35 + 55 * 2 / 3), "the \"2/ 3 pages written\" step");
    QVERIFY(r.bar.contains(90));  // "Starting verification"
    QVERIFY(nonDecreasing(r.bar));
    const QString log = find<QPlainTextEdit>(page, "flashLogView")->toPlainText();
    QVERIFY2(log.contains(QStringLiteral("$ st-flash --reset write %1 0x08000000").arg(bin_)),
             qPrintable(log));
    QVERIFY(log.contains("Flash written and verified! jolly good!"));
    QCOMPARE(find<QLabel>(page, "flashStatus")->text(), "Done: " + r.message);
    QVERIFY(find<QPushButton>(page, "flashButton")->isEnabled());
    QVERIFY(!find<QPushButton>(page, "cancelFlashButton")->isEnabled());
  }

  void elfGoesToOpenOcdAndVerifies() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QCOMPARE(page.currentTool(), FlashTool::kStFlash);
    page.setImagePath(elf_);
    QCOMPARE(page.currentTool(), FlashTool::kOpenOcd);  // only openocd writes an ELF
    const Result r = flash(page, "success");
    QVERIFY2(r.ok, qPrintable(r.message));
    QCOMPARE(r.bar, QList<int>({5, 10, 70, 75, 95, 98, 100}));
    QVERIFY(find<QPlainTextEdit>(page, "flashLogView")
                ->toPlainText()
                .contains(QStringLiteral("-c program {%1} verify reset exit").arg(elf_)));
    // st-flash cannot: refused before anything starts.
    QVERIFY(page.selectTool(FlashTool::kStFlash));
    QString error;
    QVERIFY(!page.startFlash(&error));
    QVERIFY2(error.contains("writes raw binaries"), qPrintable(error));
  }

  void dfuUtilReadsBackAndSaysSetBoot0Low() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(page.selectTool(FlashTool::kDfuUtil));
    QVERIFY(!find<QCheckBox>(page, "resetCheck")->isChecked());
    QVERIFY(!find<QCheckBox>(page, "resetCheck")->isEnabled());
    QVERIFY(find<QLabel>(page, "toolInfo")->text().contains("BOOT0"));
    const Result r = flash(page, "success");
    QVERIFY2(r.ok, qPrintable(r.message));
    QCOMPARE(r.message,
             QStringLiteral("flashed and verified; set BOOT0 low and press RESET to run it"));
    QCOMPARE(r.bar.back(), 100);
    QVERIFY(r.bar.contains(80));  // the download's end, before the read-back
  }

  void failuresGiveTheirMessages_data() {
    QTest::addColumn<int>("tool");
    QTest::addColumn<QString>("mode");
    QTest::addColumn<QString>("starts");
    QTest::addColumn<QString>("quotes");
    const int st = static_cast<int>(FlashTool::kStFlash),
              ocd = static_cast<int>(FlashTool::kOpenOcd),
              dfu = static_cast<int>(FlashTool::kDfuUtil);
    QTest::newRow("st-flash no probe") << st << "noprobe"
                                       << "no ST-LINK probe found"
                                       << "Couldn't find any ST-Link devices";
    QTest::newRow("st-flash wrong target") << st << "wrongtarget"
                                           << "the connected MCU is not an STM32F407"
                                           << "F1xx Medium-density";
    QTest::newRow("st-flash verify") << st << "verifyfail"
                                     << "verification failed"
                                     << "offset: 16384";
    QTest::newRow("openocd no probe") << ocd << "noprobe"
                                      << "no ST-LINK probe found"
                                      << "open failed";
    QTest::newRow("openocd wrong target") << ocd << "wrongtarget"
                                          << "the connected MCU is not an STM32F407"
                                          << "UNEXPECTED idcode: 0x1ba01477";
    QTest::newRow("openocd verify") << ocd << "verifyfail"
                                    << "verification failed"
                                    << "checksum mismatch";
    QTest::newRow("dfu-util no device") << dfu << "noprobe"
                                        << "no STM32 in DFU mode"
                                        << "No DFU capable USB device available";
    QTest::newRow("dfu-util verify") << dfu << "verifyfail"
                                     << "verification failed"
                                     << "first difference at 0x08000064";
  }
  void failuresGiveTheirMessages() {
    QFETCH(int, tool);
    QFETCH(QString, mode);
    QFETCH(QString, starts);
    QFETCH(QString, quotes);
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(page.selectTool(static_cast<FlashTool>(tool)));
    const Result r = flash(page, mode.toLatin1().constData());
    QVERIFY(!r.ok);
    QVERIFY2(r.message.startsWith(starts), qPrintable(r.message));
    QVERIFY2(r.message.contains(quotes), qPrintable(r.message));
    QCOMPARE(find<QLabel>(page, "flashStatus")->text(), "Failed: " + r.message);
    QVERIFY(find<QProgressBar>(page, "flashProgress")->text().endsWith("failed"));
  }

  void toolGoneAfterDetectionAndMissingImage() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(page.selectTool(FlashTool::kStFlash));
    QVERIFY(QFile::remove(QDir(tools_).filePath("st-flash")));
    QString error;
    QVERIFY(!page.startFlash(&error));
    QCOMPARE(error,
             QStringLiteral("st-flash not found on PATH (Debian: apt install stlink-tools)"));
    writeTool("st-flash", kStFlash);
    page.setImagePath(dir_.filePath("missing.bin"));
    QVERIFY(find<QLabel>(page, "imageInfo")->text().contains("not there"));
    QVERIFY(!page.startFlash(&error));
    QVERIFY2(error.startsWith("firmware image not found or empty"), qPrintable(error));
  }

  void cancelStopsTheTool() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    qputenv("FAKE_MODE", "slow");
    QSignalSpy done(&page, &FirmwarePage::flashFinished);
    QVERIFY(page.startFlash());
    auto* cancel = find<QPushButton>(page, "cancelFlashButton");
    QVERIFY(cancel->isEnabled());
    QVERIFY(!find<QPushButton>(page, "flashButton")->isEnabled());
    QTRY_VERIFY(find<QPlainTextEdit>(page, "flashLogView")->toPlainText().contains("0x08008000"));
    QElapsedTimer t;
    t.start();
    QTest::mouseClick(cancel, Qt::LeftButton);
    QVERIFY(done.wait(3000));
    QVERIFY(t.elapsed() < 3000);  // the fake would sleep 30 s
    QCOMPARE(done.first().at(0).toBool(), false);
    QVERIFY(done.first().at(1).toString().startsWith("cancelled"));
  }

  void closingThePageMidFlashEndsTheTool() {
    installAllTools();
    LinkManager links;
    auto page = std::make_unique<FirmwarePage>(links);
    waitDetected(*page);
    qputenv("FAKE_MODE", "slow");
    QVERIFY(page->startFlash());
    auto* log = find<QPlainTextEdit>(*page, "flashLogView");
    static const QRegularExpression pidLine(QStringLiteral("fake pid (\\d+)"));
    QTRY_VERIFY(pidLine.match(log->toPlainText()).hasMatch());
    const QString proc = "/proc/" + pidLine.match(log->toPlainText()).captured(1);
    QVERIFY(QFileInfo::exists(proc));
    page.reset();
    QVERIFY(!QFileInfo::exists(proc));  // killed and reaped, not left sleeping
  }

  void serialLinkToTheBoardIsClosedFirst() {
    installAllTools();
    QProcess sim;
    sim.setProgram(QStringLiteral(MOTORLAB_SIM_EXE));
    sim.setArguments({"--time-scale", "1", "--until-stdin-closes"});
    sim.start();
    QVERIFY(sim.waitForStarted(5000));
    QVERIFY(sim.waitForReadyRead(5000));
    const QString pty = QString::fromLocal8Bit(sim.readLine()).trimmed();
    QVERIFY2(pty.startsWith("/dev/pts/"), qPrintable(pty));

    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(links.connectSerial(pty, 115200, false));
    QCOMPARE(links.kind(), LinkManager::Kind::Serial);
    QSignalSpy hello(links.link(), &DeviceLink::helloReceived);
    QVERIFY(hello.wait(3000));
    auto* notice = find<QLabel>(page, "linkNotice");
    QVERIFY2(notice->text().contains(pty) && notice->text().contains("closes it first"),
             qPrintable(notice->text()));

    qputenv("FAKE_MODE", "success");
    QSignalSpy done(&page, &FirmwarePage::flashFinished);
    QVERIFY(page.startFlash());
    QVERIFY(!links.isOpen());  // closed before the tool ran
    QVERIFY(notice->text().contains("closed for flashing"));
    QVERIFY(done.wait(10000));
    QVERIFY(done.first().at(0).toBool());
    const QString log = find<QPlainTextEdit>(page, "flashLogView")->toPlainText();
    QVERIFY2(log.startsWith(QStringLiteral("# closed the serial link (")), qPrintable(log));
    QVERIFY(notice->text().contains("reconnect on the Connect page"));
    sim.closeWriteChannel();
    if (!sim.waitForFinished(3000)) sim.kill();
  }

  void simulatedDeviceStaysConnected() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    QVERIFY(links.connectSimulated(1.0));
    qputenv("FAKE_MODE", "success");
    QSignalSpy done(&page, &FirmwarePage::flashFinished);
    QVERIFY(page.startFlash());
    QVERIFY(links.isOpen());
    QVERIFY(done.wait(10000));
    QVERIFY(links.simLink() != nullptr);
    QCOMPARE(find<QLabel>(page, "linkNotice")->text(),
             QStringLiteral("No serial link to the board is open."));
  }
};

QTEST_MAIN(TestFirmwarePage)
#include "test_firmware_page.moc"
