// Flasher against the fake st-flash, openocd and dfu-util (tests/fakes/flash_tools.hpp) in a
// temporary directory put first on PATH, for FAKE_MODE = success, noprobe, wrongtarget or
// verifyfail. The test checks the command lines, the progress parsed from the output, and the
// messages.
#include <QDir>
#include <QFile>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>

#include "app/flash/flasher.hpp"
#include "fakes/flash_tools.hpp"

using motorlab::app::Flasher;
using motorlab::app::FlashError;
using motorlab::app::FlashRequest;
using motorlab::app::FlashTool;

class TestFlasher : public QObject {
  Q_OBJECT

  QTemporaryDir bin_;
  QString image_;
  QByteArray oldPath_;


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
    for (const char* tool : {"st-flash", "openocd", "dfu-util"}) {
      QVERIFY(motorlab::test::writeFakeFlashTool(bin_.path(), tool));
    }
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
