// SerialLink against motorlab-sim over a real pseudo-terminal: HELLO, a 10 s excitation (at 2x
// real time), a closed-loop step with a supplied model, and the link-lost path when the
// simulator is killed; and a whole excitation at 10x real time with the client's own
// wall-clock timing. Each test starts the simulator itself; cleanup() stops it.
#include <QElapsedTimer>
#include <QProcess>
#include <QSignalSpy>
#include <QTest>
#include <vector>

#include "app/link/serial_link.hpp"
#include "core/signal/excitation.hpp"
#include "firmware/rig_model.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::SerialLink;
namespace proto = motorlab::protocol;

class TestSerialPty : public QObject {
  Q_OBJECT

  QProcess sim_;
  QString path_;

  void startSim(const QString& timeScale) {
    sim_.setProgram(QStringLiteral(MOTORLAB_SIM_EXE));
    sim_.setArguments({"--time-scale", timeScale, "--until-stdin-closes"});
    sim_.start();
    QVERIFY(sim_.waitForStarted(5000));
    QVERIFY(sim_.waitForReadyRead(5000));
    path_ = QString::fromLocal8Bit(sim_.readLine()).trimmed();
    QVERIFY2(path_.startsWith("/dev/pts/"), qPrintable(path_));
  }

 private slots:
  void cleanup() {
    sim_.closeWriteChannel();
    if (!sim_.waitForFinished(3000)) sim_.kill();
  }

  void helloExcitationClosedLoopAndLoss() {
    startSim("2");
    if (QTest::currentTestFailed()) return;
    SerialLink link;
    link.setPortName(path_);
    link.setAutoReconnect(false);
    link.setTiming(25, 500);  // the simulator runs at 2x: 50 ms / 1 s of device time
    QSignalSpy hello(&link, &DeviceLink::helloReceived);
    std::vector<proto::Telemetry> samples;
    connect(&link, &DeviceLink::telemetryReceived, this,
            [&](const proto::Telemetry& t) { samples.push_back(t); });
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QVERIFY(hello.wait(3000));
    QCOMPARE(link.deviceInfo().board, proto::Board::kHost);

    // A 10 s random-PWM excitation, recorded from telemetry.
    proto::StartExcitation ex;
    ex.seed = 2024;
    ex.duration = 10.0f;
    QVERIFY(link.send(ex) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(!samples.empty() && samples.back().mode == proto::Mode::kIdle &&
                                 (samples.back().statusFlags & proto::flags::kExcitationDone) != 0,
                             15000);
    motorlab::signal::ExcitationSpec<float> spec;  // the message's defaults, field for field
    spec.seed = 2024;
    spec.duration = 10.0f;
    motorlab::signal::Excitation<float> expected;
    QVERIFY(expected.reset(spec).ok());
    int recorded = 0;
    for (const auto& t : samples) {
      if (t.mode != proto::Mode::kExcitation) continue;
      QCOMPARE(t.u, expected.next());
      ++recorded;
    }
    QCOMPARE(recorded, 500);

    // Closed loop: the rig's linear model, Table 1 MPC, a 2 m step.
    QVERIFY(link.send(motorlab::test::toSetModel(motorlab::test::rigLinearModel())) >= 0);
    proto::SetMpc mpc;
    QVERIFY(link.send(mpc) >= 0);
    proto::SetReference ref;  // 2 m step
    QVERIFY(link.send(ref) >= 0);
    proto::SetMode mode;
    mode.mode = proto::Mode::kClosedLoop;
    QVERIFY(link.send(mode) >= 0);
    QTest::qWait(4000);  // 8 s of device time
    QCOMPARE(link.statistics().nacks, 0u);
    QCOMPARE(samples.back().mode, proto::Mode::kClosedLoop);
    QVERIFY(std::abs(samples.back().estimatedPosition - 2.0f) < 0.02f);
    // The encoder judges the sensorless estimate: this linear model knows no Coulomb friction,
    // which costs 0.09..0.15 m depending on how the wheel came to rest (measured).
    QVERIFY(std::abs(samples.back().measuredPosition - 2.0f) < 0.25f);

    // Kill the simulator: the link is declared lost within 1 s.
    QSignalSpy state(&link, &DeviceLink::stateChanged);
    QElapsedTimer t;
    t.start();
    sim_.kill();
    QTRY_COMPARE_WITH_TIMEOUT(link.state(), DeviceLink::State::Lost, 2000);
    QVERIFY(t.elapsed() < 1000);
  }

  // At 10x the client keeps its wall-clock heartbeat (100 ms, 1 s of the device's time) and
  // loss timeout: the simulator counts the link's silence in wall time, so a 20 s excitation
  // (2 s of wall time) runs to its end, every sample arrives and nothing faults.
  void tenTimesRealTimeServesAWholeExcitation() {
    startSim("10");
    if (QTest::currentTestFailed()) return;
    SerialLink link;
    link.setPortName(path_);
    link.setAutoReconnect(false);
    QSignalSpy hello(&link, &DeviceLink::helloReceived);
    QSignalSpy faults(&link, &DeviceLink::faultReceived);
    int losses = 0;
    connect(&link, &DeviceLink::stateChanged, this,
            [&](DeviceLink::State s) { losses += s == DeviceLink::State::Lost ? 1 : 0; });
    std::vector<proto::Telemetry> samples;
    connect(&link, &DeviceLink::telemetryReceived, this,
            [&](const proto::Telemetry& t) { samples.push_back(t); });
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QVERIFY(hello.wait(3000));

    proto::StartExcitation ex;
    ex.seed = 77;
    ex.duration = 20.0f;
    QElapsedTimer wall;
    wall.start();
    QVERIFY(link.send(ex) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(!samples.empty() && samples.back().mode == proto::Mode::kIdle &&
                                 (samples.back().statusFlags & proto::flags::kExcitationDone) != 0,
                             20000);
    const qint64 wallMs = wall.elapsed();
    QCOMPARE(faults.count(), 0);
    QCOMPARE(losses, 0);
    QCOMPARE(link.state(), DeviceLink::State::Connected);

    motorlab::signal::ExcitationSpec<float> spec;
    spec.seed = 77;
    spec.duration = 20.0f;
    motorlab::signal::Excitation<float> expected;
    QVERIFY(expected.reset(spec).ok());
    int recorded = 0;
    const proto::Telemetry* previous = nullptr;
    for (const auto& t : samples) {
      if (previous != nullptr) QCOMPARE(t.sampleIndex, previous->sampleIndex + 1);  // none lost
      previous = &t;
      if (t.mode != proto::Mode::kExcitation) continue;
      QCOMPARE(t.u, expected.next());
      ++recorded;
    }
    QCOMPARE(recorded, 1000);  // 20 s at 50 Hz
    // It really ran faster than real time: 20 s of device time in at most 4 s of wall time
    // (10x asks for 2 s; the bound leaves room for a loaded machine, not for real time).
    qInfo("20 s of device time in %lld ms of wall time", static_cast<long long>(wallMs));
    QVERIFY2(wallMs < 4000, qPrintable(QString::number(wallMs)));
  }
};

QTEST_GUILESS_MAIN(TestSerialPty)
#include "test_serial_pty.moc"
