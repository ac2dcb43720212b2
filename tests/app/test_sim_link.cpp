// SimLink: the simulated device in-process behind a DeviceLink, with its fault knobs.
#include <QSignalSpy>
#include <QTest>
#include <set>

#include "app/link/sim_link.hpp"
#include "firmware/boards/host/host_board.hpp"

using motorlab::app::DeviceLink;
using motorlab::app::SimLink;
namespace proto = motorlab::protocol;

class TestSimLink : public QObject {
  Q_OBJECT

 private slots:
  void helloTelemetryAndRoundTrip() {
    SimLink link;
    link.setTimeScale(10.0);
    QSignalSpy hello(&link, &DeviceLink::helloReceived);
    QSignalSpy telemetry(&link, &DeviceLink::telemetryReceived);
    QVERIFY(link.open());
    QVERIFY(hello.wait(2000));
    QCOMPARE(link.deviceInfo().board, proto::Board::kHost);
    QCOMPARE(link.deviceInfo().protocolVersion, proto::kProtocolVersion);
    QTRY_VERIFY_WITH_TIMEOUT(telemetry.count() > 100, 3000);
    QTRY_VERIFY_WITH_TIMEOUT(link.statistics().rttMs >= 0, 2000);
    QCOMPARE(link.statistics().crcErrors, 0u);
    QCOMPARE(link.state(), DeviceLink::State::Connected);
  }

  void longRunWithByteCorruptionExecutesNoCorruptedCommand() {
    // 1e-3 of the bytes flipped in both directions for 5 minutes of device time.
    SimLink link;
    link.setTimeScale(100.0);
    link.setCorruptionRate(1e-3);
    link.setFaultSeed(7);
    std::set<float> duties;
    connect(&link, &DeviceLink::telemetryReceived, this,
            [&](const proto::Telemetry& t) { duties.insert(t.u); });
    QVERIFY(link.open());
    proto::SetMode open;
    open.mode = proto::Mode::kOpenLoop;
    QElapsedTimer clock;
    clock.start();
    int sent = 0;
    // Alternate between two duties; a corrupted command must never produce any other one.
    while (link.device()->timeUs() < 300'000'000ull && clock.elapsed() < 120000) {
      open.duty = (sent % 2 == 0) ? 10.0f : 20.0f;
      QVERIFY(link.send(open) >= 0);
      ++sent;
      QTest::qWait(5);
    }
    QVERIFY(link.device()->timeUs() >= 300'000'000ull);
    for (float d : duties) QVERIFY2(d == 0.0f || d == 10.0f || d == 20.0f, qPrintable(QString::number(d)));
    QVERIFY(duties.count(10.0f) == 1 && duties.count(20.0f) == 1);
    // The host counted the device's bad frames ...
    const auto& s = link.statistics();
    QVERIFY(s.crcErrors + s.framingErrors > 0);
    QVERIFY(link.faultCounters().bytesCorrupted > 100);
    // ... and the device counted the host's: every command that did not arrive intact was
    // rejected as a bad frame (a flipped delimiter can merge two frames into one bad one).
    const auto& d = link.device()->device().linkCounters();
    const auto accepted = d.frames;
    const auto framesSent = static_cast<std::uint32_t>(s.framesOut);
    QVERIFY(accepted < framesSent);
    QVERIFY(d.badFrames() > 0);
    QVERIFY(2 * d.badFrames() + accepted >= framesSent);
    QVERIFY(d.badFrames() <= framesSent - accepted + 2);
  }

  void commLostIsSeenByBothEnds() {
    SimLink link;
    link.setTimeScale(5.0);  // heartbeat 20 ms, host timeout 200 ms
    QVERIFY(link.open());
    QSignalSpy hello(&link, &DeviceLink::helloReceived);
    QVERIFY(hello.wait(2000));
    proto::SetMode open;
    open.mode = proto::Mode::kOpenLoop;
    open.duty = 30.0f;
    QVERIFY(link.send(open) >= 0);
    QTRY_COMPARE_WITH_TIMEOUT(link.device()->board().duty(), 30.0f, 2000);
    QSignalSpy state(&link, &DeviceLink::stateChanged);
    QElapsedTimer t;
    t.start();
    link.setCommLost(true);
    QTRY_COMPARE_WITH_TIMEOUT(link.state(), DeviceLink::State::Lost, 2000);
    QVERIFY(t.elapsed() < 1000);
    // The device stopped the motor on its own.
    QTRY_COMPARE_WITH_TIMEOUT(link.device()->board().duty(), 0.0f, 2000);
    QCOMPARE(link.device()->device().latch(), proto::FaultCode::kLinkLost);
    // The cable comes back: the link recovers.
    link.setCommLost(false);
    QTRY_COMPARE_WITH_TIMEOUT(link.state(), DeviceLink::State::Connected, 2000);
  }

  void badPlantParametersFailToOpenWithANamedError() {
    SimLink link;
    motorlab::plant::PlantParams<double> p;
    p.J = -1;
    link.setPlantParams(p);
    QVERIFY(!link.open());
    QVERIFY(link.errorString().contains("plant.J"));
    QCOMPARE(link.state(), DeviceLink::State::Disconnected);
    QCOMPARE(link.send(proto::Heartbeat{}), -1);
  }
};

QTEST_GUILESS_MAIN(TestSimLink)
#include "test_sim_link.moc"
