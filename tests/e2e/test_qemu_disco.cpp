// Firmware in the loop with the image that is flashed: motorlab-fw-stm32f407.elf (the Discovery
// board's code, firmware/boards/stm32f407-disco) in qemu-system-arm -M netduinoplus2, its USART2
// on a pseudo-terminal, driven by SerialLink. QEMU 7.2 models the USART, TIM2-5 and the NVIC but
// no RCC, GPIO, TIM1/3 functions or encoder: the image runs its control loop on TIM2's tick, its
// safety and its telemetry, with no motor (the encoder reads 0).
// GIVEN the booted Discovery image
// WHEN  the host says HELLO, listens, drives open loop, stops, clears, then goes silent
// THEN  HELLO_ACK names the Discovery board (id 1); telemetry comes at 50 Hz (device time and
//       wall time); STOP latches and motion is refused until CLEAR_FAULT; the link-loss stop
//       comes within 300 ms of the last frame.
// Real time: ~8 s. The image comes from the firmware preset (or MOTORLAB_DISCO_IMAGE); the test
// skips, saying why, only when qemu-system-arm or the image is missing.
#include <QElapsedTimer>
#include <QSignalSpy>
#include <QTest>
#include <vector>

#include "app/link/serial_link.hpp"
#include "e2e/qemu_session.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::SerialLink;
namespace proto = motorlab::protocol;

class TestQemuDisco : public QObject {
  Q_OBJECT

  motorlab::test::QemuSession qemu_;
  QString pty_;

 private slots:
  void init() {
    QString image = qEnvironmentVariable("MOTORLAB_DISCO_IMAGE");
    if (image.isEmpty()) image = QStringLiteral(MOTORLAB_DISCO_IMAGE_DEFAULT);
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

  void helloTelemetryLatchAndLinkLoss() {
    SerialLink link;
    link.setPortName(pty_);
    link.setAutoReconnect(false);
    std::vector<proto::Telemetry> samples;
    std::vector<qint64> arrivedMs;  // wall time of each sample
    QElapsedTimer wall;
    wall.start();
    connect(&link, &DeviceLink::telemetryReceived, this, [&](const proto::Telemetry& t) {
      samples.push_back(t);
      arrivedMs.push_back(wall.elapsed());
    });
    QSignalSpy faults(&link, &DeviceLink::faultReceived);
    QSignalSpy nacks(&link, &DeviceLink::nackReceived);
    QSignalSpy acks(&link, &DeviceLink::ackReceived);
    QVERIFY2(link.open(), qPrintable(link.errorString()));
    QVERIFY(motorlab::test::waitForHello(link, samples));
    const proto::HelloAck& h = link.deviceInfo();
    QCOMPARE(h.board, proto::Board::kStm32f407Disco);
    QCOMPARE(static_cast<int>(h.board), 1);
    QCOMPARE(h.protocolVersion, proto::kProtocolVersion);
    QCOMPARE(h.controlPeriodUs, 20000u);
    QCOMPARE(h.maxNp, std::uint8_t{50});
    QCOMPARE(h.latch, proto::FaultCode::kNone);

    // 50 Hz: 3 s of telemetry, in device time (the image's own TIM5 clock and sample index) and
    // in wall time as the host receives it.
    const std::size_t first = samples.size();
    QTest::qWait(3000);
    const std::size_t n = samples.size() - first;
    QVERIFY2(n >= 140 && n <= 160, qPrintable(QString::number(n)));
    int gaps = 0;
    for (std::size_t i = first + 1; i < samples.size(); ++i) {
      gaps += samples[i].sampleIndex != samples[i - 1].sampleIndex + 1 ? 1 : 0;
    }
    QCOMPARE(gaps, 0);
    const double deviceS =
        static_cast<double>(samples.back().timeUs - samples[first].timeUs) * 1e-6;
    const double deviceHz = static_cast<double>(n - 1) / deviceS;
    const double wallHz = static_cast<double>(n - 1) * 1000.0 /
                          static_cast<double>(arrivedMs.back() - arrivedMs[first]);
    qInfo("telemetry: %zu samples, %.2f Hz in device time, %.2f Hz in wall time", n, deviceHz,
          wallHz);
    QVERIFY2(std::abs(deviceHz - 50.0) < 0.5, qPrintable(QString::number(deviceHz)));
    QVERIFY2(std::abs(wallHz - 50.0) < 2.5, qPrintable(QString::number(wallHz)));

    // The latch: open loop runs; STOP latches; motion is refused until CLEAR_FAULT.
    QVERIFY(link.send(proto::SetMode{proto::Mode::kOpenLoop, 30.0f}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(
        samples.back().mode == proto::Mode::kOpenLoop && samples.back().u == 30.0f, 2000);
    QVERIFY(link.send(proto::Stop{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(faults.count() == 1, 1000);
    QCOMPARE(faults.at(0).at(0).value<proto::Fault>().code, proto::FaultCode::kEstop);
    QTRY_VERIFY_WITH_TIMEOUT(samples.back().latch == proto::FaultCode::kEstop, 1000);
    QVERIFY((samples.back().statusFlags & proto::flags::kLatched) != 0);
    QCOMPARE(samples.back().u, 0.0f);
    const int refused = link.send(proto::SetMode{proto::Mode::kOpenLoop, 30.0f});
    QTRY_VERIFY_WITH_TIMEOUT(nacks.count() == 1, 1000);
    const auto nack = nacks.at(0).at(0).value<proto::Nack>();
    QCOMPARE(static_cast<int>(nack.seq), refused);
    QCOMPARE(nack.code, proto::Error::kLatched);
    QCOMPARE(nack.detail, static_cast<std::uint8_t>(proto::FaultCode::kEstop));
    QTest::qWait(200);
    QCOMPARE(samples.back().mode, proto::Mode::kIdle);
    const int clear = link.send(proto::ClearFault{});
    QTRY_VERIFY_WITH_TIMEOUT(
        [&] {
          for (const auto& a : acks) {
            if (a.at(0).toInt() == clear) return true;
          }
          return false;
        }(),
        1000);
    QTRY_VERIFY_WITH_TIMEOUT(samples.back().latch == proto::FaultCode::kNone, 1000);
    QVERIFY(link.send(proto::SetMode{proto::Mode::kOpenLoop, 30.0f}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(samples.back().mode == proto::Mode::kOpenLoop, 1000);

    // Silence: the motor stops within 300 ms of the last frame, and the device latches.
    const motorlab::test::LinkLossStop stop = motorlab::test::linkLossStop(link);
    qInfo("link-loss stop: u = 0 on the device %lld ms after the last frame was written (the "
          "sample received after %lld ms; the device counted %.1f ms of silence)",
          static_cast<long long>(stop.stopMs), static_cast<long long>(stop.receivedMs),
          static_cast<double>(stop.fault.value));
    QVERIFY2(stop.stopMs >= 0 && stop.stopMs <= 300, qPrintable(QString::number(stop.stopMs)));
    QCOMPARE(stop.fault.code, proto::FaultCode::kLinkLost);
    QVERIFY(stop.fault.value <= 300.0f);
    QTRY_VERIFY_WITH_TIMEOUT(samples.back().latch == proto::FaultCode::kLinkLost, 1000);
  }
};

QTEST_GUILESS_MAIN(TestQemuDisco)
#include "test_qemu_disco.moc"
