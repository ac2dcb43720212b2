// motorlab-cli and a latched device: motorlab-sim on a pseudo-terminal (one device across
// several CLI runs), latched by a STOP from a first client.
// GIVEN  a device latched by an e-stop
// WHEN   motorlab-cli info / experiment run without and then with --clear-fault
// THEN   without it they say the device is latched, why, and that --clear-fault clears it
//        (info still answers; experiment fails with 69 and records nothing); with it the
//        latch is cleared and the experiment runs.
// ~3 s (the simulator in real time, a 1 s experiment).
#include <QFileInfo>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>

#include "tests/app/run_program.hpp"

#include "app/link/serial_link.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::SerialLink;
namespace proto = motorlab::protocol;

namespace {

using motorlab::test::cli;
using motorlab::test::Run;

}  // namespace

class TestCliLatch : public QObject {
  Q_OBJECT

  QProcess sim_;
  QString pty_;
  QTemporaryDir dir_;

 private slots:
  void init() {
    sim_.setProgram(QStringLiteral(MOTORLAB_SIM_EXE));
    // Real time: the CLI heartbeats every 100 ms of wall time, whatever the device's clock.
    sim_.setArguments({"--time-scale", "1", "--until-stdin-closes"});
    sim_.start();
    QVERIFY(sim_.waitForStarted(5000));
    QVERIFY(sim_.waitForReadyRead(5000));
    pty_ = QString::fromLocal8Bit(sim_.readLine()).trimmed();
    QVERIFY2(pty_.startsWith("/dev/pts/"), qPrintable(pty_));
  }
  void cleanup() {
    sim_.closeWriteChannel();
    if (!sim_.waitForFinished(3000)) sim_.kill();
  }

  void aLatchedDeviceIsClearedOnlyWhenAsked() {
    {
      // A first client stops the device and goes away.
      SerialLink link;
      link.setPortName(pty_);
      link.setAutoReconnect(false);
      QSignalSpy faults(&link, &DeviceLink::faultReceived);
      QVERIFY2(link.open(), qPrintable(link.errorString()));
      QTRY_VERIFY_WITH_TIMEOUT(link.hasDeviceInfo(), 3000);
      QVERIFY(link.send(proto::Stop{}) >= 0);
      QVERIFY(faults.wait(2000));
      QTRY_COMPARE_WITH_TIMEOUT(link.deviceLatch(), proto::FaultCode::kEstop, 1000);
    }
    Run r = cli({"--json", "info", "--device", pty_});
    QVERIFY2(r.code == 0, qPrintable(QStringLiteral("%1: %2").arg(r.code).arg(r.err)));
    QVERIFY2(r.err.contains("latched after e-stop") && r.err.contains("--clear-fault"),
             qPrintable(r.err));
    QCOMPARE(QJsonDocument::fromJson(r.out.toUtf8()).object()["latched"].toString(),
             QStringLiteral("e-stop"));

    const QString out = dir_.filePath("x.csv");
    r = cli({"experiment", "--device", pty_, "--out", out, "--duration", "1"});
    QCOMPARE(r.code, 69);
    QVERIFY2(
        r.err.contains("the device is latched after e-stop") && r.err.contains("--clear-fault"),
        qPrintable(r.err));
    QVERIFY(!QFileInfo::exists(out));  // nothing was started, nothing recorded

    r = cli({"experiment", "--device", pty_, "--out", out, "--duration", "1", "--clear-fault"});
    QVERIFY2(r.code == 0, qPrintable(QStringLiteral("%1: %2").arg(r.code).arg(r.err)));
    QVERIFY2(r.err.contains("cleared the device's latch (e-stop)"), qPrintable(r.err));
    QVERIFY(QFileInfo::exists(out));
    r = cli({"--json", "info", "--device", pty_});
    QVERIFY(QJsonDocument::fromJson(r.out.toUtf8()).object()["latched"].isNull());
  }
};

QTEST_GUILESS_MAIN(TestCliLatch)
#include "test_cli_latch.moc"
