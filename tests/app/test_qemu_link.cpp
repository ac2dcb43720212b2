// QemuLink: the real QEMU firmware image as a DeviceLink.
// GIVEN qemu-system-arm and the image built by the firmware preset (or MOTORLAB_QEMU_IMAGE)
// WHEN  the link opens, runs, closes; QEMU is stopped from outside; the image is garbage
// THEN  HELLO_ACK names the QEMU board and telemetry flows; close ends the QEMU process; a QEMU
//       that dies turns the link Lost with its output quoted; a missing image, a missing
//       qemu-system-arm and a QEMU that refuses its command line are open() errors that say so.
// QEMU runs in real time; the whole test takes ~10 s. The tests that boot skip, saying why,
// only when qemu-system-arm or the image is missing.
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>
#include <cmath>
#include <csignal>

#include "app/link/qemu_link.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::QemuLink;
namespace proto = motorlab::protocol;

namespace {

bool processAlive(qint64 pid) {
  return pid > 0 && QFileInfo::exists(QStringLiteral("/proc/%1").arg(pid));
}

}  // namespace

class TestQemuLink : public QObject {
  Q_OBJECT

  bool haveQemu() const {
    return !QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty();
  }

 private slots:
  void bootsTheImageTalksAndKillsQemuOnClose() {
    if (!haveQemu()) QSKIP("qemu-system-arm not found on PATH (Debian: qemu-system-arm)");
    const QString image = QemuLink::defaultImagePath();
    if (!QFileInfo::exists(image)) QSKIP(qPrintable(image + " not built (firmware preset)"));
    QemuLink link;
    QCOMPARE(link.resolvedImagePath(), image);
    std::vector<proto::Telemetry> samples;
    connect(&link, &DeviceLink::telemetryReceived, this,
            [&](const proto::Telemetry& t) { samples.push_back(t); });
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QVERIFY2(link.ptyPath().startsWith("/dev/pts/"), qPrintable(link.ptyPath()));
    QVERIFY(link.description().contains("motorlab-fw-qemu.elf"));
    const qint64 pid = link.qemuProcessId();
    QVERIFY(processAlive(pid));
    // HELLO is repeated until answered: QEMU's pty drops output until it polls the client.
    QTRY_VERIFY_WITH_TIMEOUT(link.hasDeviceInfo(), 5000);
    QCOMPARE(link.deviceInfo().board, proto::Board::kQemuNetduinoplus2);
    QCOMPARE(link.deviceInfo().controlPeriodUs, 20000u);
    // Idle telemetry at the 50 Hz control rate: the device clock (QEMU's SysTick) advances
    // 20 ms per control period, whatever the host's load does to the wall-clock rate.
    samples.clear();
    QTRY_VERIFY_WITH_TIMEOUT(samples.size() >= 20, 5000);
    const double periods =
        static_cast<double>(samples.back().sampleIndex - samples.front().sampleIndex);
    const double deviceSeconds =
        static_cast<double>(samples.back().timeUs - samples.front().timeUs) * 1e-6;
    QVERIFY(periods >= 19);
    // QEMU's timers follow the host clock without -icount, so allow a tenth of jitter.
    QVERIFY2(std::abs(deviceSeconds - 0.02 * periods) < 0.1 * 0.02 * periods,
             qPrintable(QString::number(deviceSeconds)));
    QCOMPARE(samples.back().mode, proto::Mode::kIdle);
    QCOMPARE(link.state(), DeviceLink::State::Connected);

    link.close();
    QCOMPARE(link.state(), DeviceLink::State::Disconnected);
    QVERIFY2(!processAlive(pid), "QEMU outlived close()");
  }

  void qemuStoppedFromOutsideIsALostLink() {
    if (!haveQemu()) QSKIP("qemu-system-arm not found on PATH");
    if (!QFileInfo::exists(QemuLink::defaultImagePath())) QSKIP("QEMU image not built");
    QemuLink link;
    QSignalSpy errors(&link, &DeviceLink::errorOccurred);
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QTRY_VERIFY_WITH_TIMEOUT(link.hasDeviceInfo(), 5000);
    QVERIFY(::kill(static_cast<pid_t>(link.qemuProcessId()), SIGTERM) == 0);
    QTRY_COMPARE_WITH_TIMEOUT(link.state(), DeviceLink::State::Lost, 3000);
    // QEMU says why it ended, and the first error quotes it (the pty's own error, which may
    // come first, waits for QEMU's exit).
    QVERIFY(!errors.isEmpty());
    const QString first = errors.first().first().toString();
    QVERIFY2(first.contains("QEMU exited") && first.contains("terminating on signal 15"),
             qPrintable(first));
    QVERIFY(link.description().endsWith(", exited"));
    link.close();
    QCOMPARE(link.state(), DeviceLink::State::Disconnected);
  }

  void aCrashingImageIsALostLinkWithQemusDump() {
    if (!haveQemu()) QSKIP("qemu-system-arm not found on PATH");
    QTemporaryDir dir;
    const QString garbage = dir.filePath("garbage.elf");
    QFile f(garbage);
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write("not an ARM image\n");
    f.close();
    QemuLink link;
    link.setImagePath(garbage);
    QSignalSpy errors(&link, &DeviceLink::errorOccurred);
    // QEMU opens the pty, then the CPU locks up on the empty vector table and QEMU aborts.
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QTRY_COMPARE_WITH_TIMEOUT(link.state(), DeviceLink::State::Lost, 5000);
    const QString first = errors.first().first().toString();
    QVERIFY2(first.contains("QEMU crashed") && first.contains("Lockup"), qPrintable(first));
    QVERIFY(!link.hasDeviceInfo());
  }

  void missingImageIsAnOpenErrorNamingThePath() {
    if (!haveQemu()) QSKIP("qemu-system-arm not found on PATH");
    QemuLink link;
    link.setImagePath("/nonexistent/motorlab-fw-qemu.elf");
    QVERIFY(!link.open());
    QCOMPARE(link.state(), DeviceLink::State::Disconnected);
    QVERIFY2(link.errorString().contains("/nonexistent/motorlab-fw-qemu.elf not found"),
             qPrintable(link.errorString()));

    // MOTORLAB_QEMU_IMAGE picks the image when none is set.
    qputenv("MOTORLAB_QEMU_IMAGE", "/nonexistent/from-env.elf");
    QemuLink fromEnv;
    QCOMPARE(fromEnv.resolvedImagePath(), QStringLiteral("/nonexistent/from-env.elf"));
    QVERIFY(!fromEnv.open());
    qunsetenv("MOTORLAB_QEMU_IMAGE");
    QVERIFY2(fromEnv.errorString().contains("/nonexistent/from-env.elf not found"),
             qPrintable(fromEnv.errorString()));
  }

  void missingQemuIsAnOpenError() {
    QTemporaryDir empty;
    const QByteArray path = qgetenv("PATH");
    qputenv("PATH", empty.path().toLocal8Bit());
    QemuLink link;
    const bool opened = link.open();
    qputenv("PATH", path);
    QVERIFY(!opened);
    QVERIFY2(link.errorString().contains("qemu-system-arm not found on PATH"),
             qPrintable(link.errorString()));
  }

  void qemuRefusingItsCommandLineIsQuoted() {
    if (!haveQemu()) QSKIP("qemu-system-arm not found on PATH");
    if (!QFileInfo::exists(QemuLink::defaultImagePath())) QSKIP("QEMU image not built");
    QemuLink link;
    link.setExtraArguments({"-no-such-option"});
    QVERIFY(!link.open());
    QCOMPARE(link.state(), DeviceLink::State::Disconnected);
    QVERIFY2(link.errorString().contains("QEMU exited (code 1) before opening its serial port") &&
                 link.errorString().contains("-no-such-option: invalid option"),
             qPrintable(link.errorString()));
  }
};

QTEST_GUILESS_MAIN(TestQemuLink)
#include "test_qemu_link.moc"
