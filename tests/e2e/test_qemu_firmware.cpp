// Firmware in the loop: the QEMU image (firmware/app + core + the qemu-netduinoplus2 board,
// cross-compiled for the Cortex-M4F) booted in qemu-system-arm -M netduinoplus2, its USART2 on
// a pseudo-terminal, driven by SerialLink exactly as the desktop drives a Discovery board.
// GIVEN the booted image
// WHEN  the host says HELLO, runs a short excitation, a closed-loop step, then goes silent
// THEN  HELLO_ACK names the QEMU board; telemetry u equals core/signal's excitation for the
//       seed; the step converges on the rig's simulated motor; silence stops the motor within
//       300 ms of the last frame and latches the device.
// QEMU runs in real time (SysTick at 50 Hz), so this test takes ~15 s; the `current` estimator's
// run on the image ~7 s more.
//
// The image comes from the firmware preset (build/firmware/firmware/motorlab-fw-qemu.elf, or
// MOTORLAB_QEMU_IMAGE in the environment). The test skips, saying why, only when
// qemu-system-arm or the image is missing.
#include <QSignalSpy>
#include <QTest>
#include <algorithm>
#include <cmath>
#include <vector>

#include "app/link/serial_link.hpp"
#include "core/signal/excitation.hpp"
#include "e2e/qemu_session.hpp"
#include "firmware/rig_model.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::SerialLink;
namespace proto = motorlab::protocol;

class TestQemuFirmware : public QObject {
  Q_OBJECT

  motorlab::test::QemuSession qemu_;
  QString pty_;

 private slots:
  void init() {
    QString image = qEnvironmentVariable("MOTORLAB_QEMU_IMAGE");
    if (image.isEmpty()) image = QStringLiteral(MOTORLAB_QEMU_IMAGE_DEFAULT);
    if (const QString why = motorlab::test::QemuSession::unavailable(image); !why.isEmpty()) {
      QSKIP(qPrintable(why));
    }
    pty_ = qemu_.boot(image);
    QVERIFY2(!pty_.isEmpty(), qPrintable("no pty from QEMU: " + qemu_.output()));
  }
  void cleanup() {
    qemu_.stop();
    pty_.clear();
  }

  void helloExcitationClosedLoopAndLinkLoss() {
    SerialLink link;
    link.setPortName(pty_);
    link.setAutoReconnect(false);
    QSignalSpy hello(&link, &DeviceLink::helloReceived);
    std::vector<proto::Telemetry> samples;
    connect(&link, &DeviceLink::telemetryReceived, this,
            [&](const proto::Telemetry& t) { samples.push_back(t); });
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QVERIFY(motorlab::test::waitForHello(link, samples));
    QCOMPARE(link.deviceInfo().board, proto::Board::kQemuNetduinoplus2);
    QCOMPARE(link.deviceInfo().controlPeriodUs, 20000u);

    // A 4 s random-PWM excitation (200 samples); the firmware's float arithmetic on the
    // Cortex-M4F must reproduce core/signal on the host for the same seed.
    proto::StartExcitation ex;
    ex.seed = 2024;
    ex.duration = 4.0f;
    QVERIFY(link.send(ex) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(!samples.empty() && samples.back().mode == proto::Mode::kIdle &&
                                 (samples.back().statusFlags & proto::flags::kExcitationDone) != 0,
                             8000);
    motorlab::signal::ExcitationSpec<float> spec;  // the message's defaults, field for field
    spec.seed = 2024;
    spec.duration = 4.0f;
    motorlab::signal::Excitation<float> expected;
    QVERIFY(expected.reset(spec).ok());
    int recorded = 0;
    bool moved = false;
    for (const auto& t : samples) {
      if (t.mode != proto::Mode::kExcitation) continue;
      QCOMPARE(t.u, expected.next());
      moved = moved || t.encoderCounts != samples.front().encoderCounts;
      ++recorded;
    }
    QCOMPARE(recorded, 200);
    QVERIFY2(moved, "the simulated motor in the image never moved");

    // Closed loop on the rig's linear model, Table 1 MPC, a 2 m step: converges on the image's
    // nonlinear plant (friction, dead band) as in the host's pty test.
    QVERIFY(link.send(motorlab::test::toSetModel(motorlab::test::rigLinearModel())) >= 0);
    QVERIFY(link.send(proto::SetMpc{}) >= 0);
    QVERIFY(link.send(proto::SetReference{}) >= 0);  // 2 m step
    proto::SetMode mode;
    mode.mode = proto::Mode::kClosedLoop;
    QVERIFY(link.send(mode) >= 0);
    // 8 s in closed loop (the step overshoots ~28 % and settles in ~4 s), then the last second
    // must sit on the target: a crossing of 2 m on the way up does not count. The estimate is
    // the controlled quantity; the encoder only judges it, and the plant's Coulomb friction and
    // dead band (absent from the linear model) leave the wheel 4-8 % short over runs whose
    // commands land on different ticks of the real-time clock.
    const auto closedLoopSamples = [&] {
      return std::count_if(samples.begin(), samples.end(), [](const proto::Telemetry& t) {
        return t.mode == proto::Mode::kClosedLoop;
      });
    };
    QTRY_VERIFY_WITH_TIMEOUT(closedLoopSamples() >= 400, 12000);
    QVERIFY(samples.size() >= 50);
    for (auto it = samples.end() - 50; it != samples.end(); ++it) {
      QCOMPARE(it->mode, proto::Mode::kClosedLoop);
      QVERIFY2(std::abs(it->estimatedPosition - 2.0f) < 0.02f,
               qPrintable(QString::number(it->estimatedPosition)));
      QVERIFY2(std::abs(it->measuredPosition - 2.0f) < 0.2f,
               qPrintable(QString::number(it->measuredPosition)));
    }
    QCOMPARE(link.statistics().nacks, 0u);
    QVERIFY(samples.back().qpIterations < 50);
    // The control step's cost as the firmware measures it (SysTick cycles at 168 MHz of QEMU's
    // virtual clock, which follows the host's wall clock, or the instruction count under
    // -icount shift=0, 1 ns per instruction: then solveTimeUs x 1000 = instructions).
    std::vector<int> cost;
    int maxIterations = 0, constrained = 0;
    for (const auto& t : samples) {
      if (t.mode != proto::Mode::kClosedLoop) continue;
      cost.push_back(t.solveTimeUs);
      maxIterations = std::max(maxIterations, static_cast<int>(t.qpIterations));
      if ((t.statusFlags & proto::flags::kConstraintActive) != 0) ++constrained;
    }
    std::sort(cost.begin(), cost.end());
    qInfo(
        "closed loop: estimate %.3f m, encoder %.3f m; control step solveTimeUs median %d, "
        "max %d over %zu steps (%d with an active constraint, up to %d QP iterations)",
        static_cast<double>(samples.back().estimatedPosition),
        static_cast<double>(samples.back().measuredPosition), cost[cost.size() / 2], cost.back(),
        cost.size(), constrained, maxIterations);

    // Heartbeats stop; the device must stop the motor within 300 ms of the last frame on its
    // own, and latch.
    const motorlab::test::LinkLossStop stop = motorlab::test::linkLossStop(link);
    qInfo("link-loss stop: u = 0 on the device %lld ms after the last frame was written (the "
          "sample received after %lld ms; the device counted %.1f ms of silence)",
          static_cast<long long>(stop.stopMs), static_cast<long long>(stop.receivedMs),
          static_cast<double>(stop.fault.value));
    QVERIFY2(stop.stopMs >= 0 && stop.stopMs <= 300, qPrintable(QString::number(stop.stopMs)));
    QCOMPARE(stop.fault.code, proto::FaultCode::kLinkLost);
    QVERIFY(stop.fault.value <= 300.0f);
    QTRY_VERIFY_WITH_TIMEOUT(
        !samples.empty() && (samples.back().statusFlags & proto::flags::kLatched) != 0, 1000);
    const proto::Telemetry last = samples.back();
    QCOMPARE(last.mode, proto::Mode::kIdle);
    QCOMPARE(last.u, 0.0f);
    QCOMPARE(last.latch, proto::FaultCode::kLinkLost);
  }

  // The image runs the `current` estimator on its board's current and supply: SET_ESTIMATOR
  // (current) with DESIGN.md's rig constants is taken, the closed-loop run calibrates at rest
  // (151 periods flagged, the wheel still), then a 0.5 m step on the rig's linear model (no
  // friction in it: the back-EMF speed and the stick logic see what the model misses) lands and
  // the estimate follows the encoder. ~8 s in real time.
  void currentEstimatorCalibratesAtRestThenRuns() {
    SerialLink link;
    link.setPortName(pty_);
    link.setAutoReconnect(false);
    std::vector<proto::Telemetry> samples;
    connect(&link, &DeviceLink::telemetryReceived, this,
            [&](const proto::Telemetry& t) { samples.push_back(t); });
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QVERIFY(motorlab::test::waitForHello(link, samples));
    proto::SetEstimator current;
    current.kind = proto::EstimatorKind::kCurrent;
    current.deadBand = 2.0f;
    current.frictionPositive = 100.0f * 0.6f * (0.5f / 0.504f) / 24.0f;  // tauC / Kt at rest
    current.frictionNegative = -current.frictionPositive;
    current.resistance = 0.6f;
    current.inductance = 1.5e-3f;
    current.backEmf = 0.504f / 0.13f;
    proto::SetReference step;
    step.amplitude = 0.5f;
    QVERIFY(link.send(motorlab::test::toSetModel(motorlab::test::rigLinearModel())) >= 0);
    QVERIFY(link.send(proto::SetMpc{}) >= 0);
    QVERIFY(link.send(current) >= 0);
    QVERIFY(link.send(step) >= 0);
    QVERIFY(link.send(proto::SetMode{proto::Mode::kClosedLoop, 0.0f}) >= 0);
    const auto running = [&] {
      return std::count_if(samples.begin(), samples.end(), [](const proto::Telemetry& t) {
        return t.mode == proto::Mode::kClosedLoop &&
               (t.statusFlags & proto::flags::kCalibrating) == 0;
      });
    };
    QTRY_VERIFY_WITH_TIMEOUT(running() >= 250, 13000);  // 5 s after the calibration
    QCOMPARE(link.statistics().nacks, 0u);
    int calibrating = 0;
    for (const auto& t : samples) {
      if ((t.statusFlags & proto::flags::kCalibrating) == 0) continue;
      ++calibrating;
      QCOMPARE(t.measuredPosition, 0.0f);  // the wheel stays put
      QVERIFY(std::isfinite(t.current));
    }
    QCOMPARE(calibrating, 151);
    const proto::Telemetry& last = samples.back();
    QCOMPARE(last.mode, proto::Mode::kClosedLoop);
    QVERIFY2(std::abs(last.measuredPosition - 0.5f) < 0.03f,
             qPrintable(QString::number(last.measuredPosition)));
    QVERIFY2(std::abs(last.estimatedPosition - last.measuredPosition) < 0.02f,
             qPrintable(QString::number(last.estimatedPosition)));
    link.send(proto::SetMode{});
  }
};

QTEST_GUILESS_MAIN(TestQemuFirmware)
#include "test_qemu_firmware.moc"
