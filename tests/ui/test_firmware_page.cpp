// The Firmware page offscreen against the fake st-flash, openocd and dfu-util
// (tests/fakes/flash_tools.hpp) in a temporary directory that is all of PATH (with the few
// coreutils they call linked beside them, so a real tool installed on the machine cannot answer
// instead), for --version and FAKE_MODE = success, noprobe, wrongtarget, verifyfail or slow.
// GIVEN the page over a LinkManager
// WHEN  the tools are detected and Flash is clicked
// THEN  the tool list says what is on PATH with versions; the progress bar reaches 100 % on
//       success; each failure shows its message; a serial link to the board is closed first;
//       a file that is not firmware for the board is named as such and not flashed.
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

#include "fakes/flash_tools.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/firmware_page.hpp"
#include "ui_test_util.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::FlashTool;
using motorlab::ui::FirmwarePage;
using motorlab::ui::LinkManager;
using motorlab::test::find;

namespace {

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

  void writeTool(const QString& name) { QVERIFY(motorlab::test::writeFakeFlashTool(tools_, name)); }
  void installAllTools() {
    writeTool("st-flash");
    writeTool("openocd");
    writeTool("dfu-util");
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
    // Patterned bytes behind what the page checks: the .bin's vector table (stack at the top
    // of SRAM, a Thumb reset address in flash), the .elf's header (32-bit, little-endian, ARM).
    QByteArray bytes(43420, '\0');
    for (int i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>(i * 31 + 7);
    QByteArray bin = bytes;
    bin.replace(0, 8, QByteArray("\x00\x00\x02\x20\x89\x01\x00\x08", 8));
    QByteArray elf = bytes;
    elf.replace(0, 20, QByteArray("\x7f" "ELF\x01\x01\x01\0\0\0\0\0\0\0\0\0\x02\0\x28\0", 20));
    for (const auto& [path, content] : {std::pair{bin_, bin}, std::pair{elf_, elf}}) {
      QFile f(path);
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write(content);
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
    writeTool("st-flash");
    writeTool("dfu-util");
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
    writeTool("openocd");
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
    writeTool("st-flash");
    page.setImagePath(dir_.filePath("missing.bin"));
    QVERIFY(find<QLabel>(page, "imageInfo")->text().contains("not there"));
    QVERIFY(!page.startFlash(&error));
    QVERIFY2(error.startsWith("firmware image not found or empty"), qPrintable(error));
  }

  // Files that are not firmware for the board, chosen by mistake: each is named with what is
  // wrong, beside the file and on Flash, and no tool is run.
  void aFileThatIsNotFirmwareIsNotFlashed() {
    installAllTools();
    LinkManager links;
    FirmwarePage page(links);
    waitDetected(page);
    const auto write = [&](const char* name, const QByteArray& bytes) {
      const QString path = dir_.filePath(QString::fromLatin1(name));
      QFile f(path);
      if (!f.open(QIODevice::WriteOnly)) qWarning("cannot write %s", name);
      f.write(bytes);
      return path;
    };
    QByteArray x86Elf("\x7f" "ELF\x02\x01\x01\0\0\0\0\0\0\0\0\0\x03\0\x3e\0", 20);
    x86Elf.append(QByteArray(200, '\0'));
    const struct {
      QString path;
      FlashTool tool;
      QString says;
    } cases[] = {
        {write("notes.bin", "hello, this is a text file\n"), FlashTool::kStFlash,
         QStringLiteral("not an STM32F4 firmware image: it does not start with a vector table "
                        "(stack pointer in RAM, reset address in flash at 0x08000000)")},
        {write("notes.elf", "hello, this is a text file\n"), FlashTool::kOpenOcd,
         QStringLiteral("not an ELF file (it does not start with the ELF header)")},
        {write("ls.elf", x86Elf), FlashTool::kOpenOcd,
         QStringLiteral("an ELF file for another machine (64-bit, e_machine 62), not the STM32's "
                        "32-bit ARM")},
        {write("huge.bin", QByteArray("\x00\x00\x02\x20\x89\x01\x00\x08", 8) +
                               QByteArray(1088 * 1024 - 8, '\xff')),
         FlashTool::kStFlash, QStringLiteral("1088 KiB, more than the STM32F407's 1024 KiB of flash")},
    };
    for (const auto& c : cases) {
      page.setImagePath(c.path);
      QVERIFY(page.selectTool(c.tool));
      const QString info = find<QLabel>(page, "imageInfo")->text();
      QVERIFY2(info.endsWith(QStringLiteral("Not flashed: ") + c.says + QLatin1Char('.')), qPrintable(info));
      QString error;
      QVERIFY(!page.startFlash(&error));
      QCOMPARE(error, c.path + QStringLiteral(": ") + c.says);
      QCOMPARE(find<QLabel>(page, "flashStatus")->text(), QStringLiteral("Failed: ") + error);
      QVERIFY(!page.isFlashing());
    }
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
    QVERIFY2(notice->text().startsWith("Flashing needs no serial link") &&
                 notice->text().contains(pty) &&
                 notice->text().contains("closes the open serial link"),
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
             QStringLiteral("Flashing needs no serial link: the tool works over USB. The "
                            "connected simulated device is not a board and is left alone."));
  }
};

QTEST_MAIN(TestFirmwarePage)
#include "test_firmware_page.moc"
