// E-STOP against a run still being configured, on the simulated device (SimLink): a STOP
// injected after each command of a configuration sequence (SET_MODE idle, SET_ESTIMATOR
// sensorless, SET_MODEL, SET_MPC, SET_ESTIMATOR, SET_REFERENCE, the setpoint chunks, SET_MODE
// closed loop), at every position,
// with random delays before the STOP and on the device's answers so that ACKs, queued commands
// and the STOP interleave differently each time. Half the trials are a tracking run
// (RunRecorder), half a bare CommandSequence as the Control page's upload uses it.
// GIVEN  a run configuring the device, command by command, each after the last one's ACK
// WHEN   STOP is sent after the k-th command (at once, or a random 0..3 ms later)
// THEN   the motor never ends driven: the device is idle, latched by the e-stop, u = 0 and the
//        bridge off, and stays so; no command that would move the motor left the host after
//        the STOP (the device never had to refuse one as latched); the run ends recording.
// 120 interleavings, at 100x real time: a few seconds.
#include <QElapsedTimer>
#include <QEventLoop>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>
#include <QTimer>
#include <random>

#include "app/link/sim_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "core/protocol/model_frame.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "firmware/rig_model.hpp"

using namespace motorlab::app;
namespace proto = motorlab::protocol;

namespace {
// Runs the event loop until pred() holds (checked every millisecond), at most timeoutMs.
// QTest::qWaitFor sleeps 10 ms between checks without processing events, which would let the
// simulated device idle for most of the test.
template <typename Pred>
bool waitUntil(Pred pred, int timeoutMs) {
  QEventLoop loop;
  QTimer poll;
  QElapsedTimer clock;
  clock.start();
  QObject::connect(&poll, &QTimer::timeout, &loop, [&] {
    if (pred() || clock.elapsed() > timeoutMs) loop.quit();
  });
  poll.start(1);
  if (!pred()) loop.exec();
  return pred();
}
}  // namespace

class TestEstopRace : public QObject {
  Q_OBJECT

 private slots:
  void stopAfterEveryCommandOfASequenceNeverLeavesTheMotorDriven() {
    QTemporaryDir dir;
    SimLink link;
    link.setTimeScale(100.0);
    QSignalSpy hello(&link, &DeviceLink::helloReceived);
    QVERIFY(link.open() && hello.wait(2000));
    auto* sim = link.device();
    int latchedRefusals = 0;
    connect(&link, &DeviceLink::nackReceived, this, [&](const proto::Nack& n) {
      if (n.code == proto::Error::kLatched) ++latchedRefusals;
    });
    std::mt19937 rng(20261213);
    std::uniform_int_distribution<int> delayMs(0, 3);
    std::uniform_int_distribution<int> answerDelayMs(0, 4);
    std::bernoulli_distribution streamed(0.5);
    constexpr int kTrials = 120;
    int positionsSeen[9] = {};
    for (int trial = 0; trial < kTrials; ++trial) {
      const bool bare = trial % 2 == 1;
      TrackPlan plan;
      plan.model = motorlab::test::rigLinearModel();
      plan.duration = 2.0;
      if (!bare && streamed(rng)) plan.setpoints.assign(120, 1.0f);  // + SET_REFERENCE, 3 chunks
      const int commands = plan.setpoints.empty() ? 7 : 9;
      const int position = (trial / 2) % commands;  // STOP after this command's ACK (0 = first)
      const int delay = delayMs(rng);
      link.setDelayMs(answerDelayMs(rng));
      ++positionsSeen[position];

      RunRecorder run(&link);
      CommandSequence upload(&link);
      QSignalSpy finished(&run, &RunRecorder::finished);
      QSignalSpy uploadFailed(&upload, &CommandSequence::failed);
      CommandSequence* sequence = &upload;
      QString error;
      if (bare) {
        upload.add(proto::SetMode{});
        upload.addModel(plan.model);
        upload.add(plan.mpc);
        upload.add(plan.estimator);
        upload.add(plan.reference);
        upload.add(proto::SetMode{proto::Mode::kClosedLoop, 0.0f});
      } else {
        QVERIFY2(run.startTracking(plan, dir.filePath(QStringLiteral("run%1.csv").arg(trial)), {},
                                   error),
                 qPrintable(error));
        sequence = run.findChild<CommandSequence*>();  // the run's configuration
        QVERIFY(sequence != nullptr);
      }
      int acked = 0;
      bool stopSent = false;
      connect(sequence, &CommandSequence::commandAcked, this, [&](const QString&) {
        if (acked++ != position) return;
        const auto stop = [&] {
          stopSent = true;
          QVERIFY(link.send(proto::Stop{}) >= 0);
        };
        if (delay == 0) {
          stop();  // from inside the ACK: before the sequence can send the next command
        } else {
          QTimer::singleShot(delay, &link, stop);
        }
      });
      if (bare) QVERIFY2(upload.start(error), qPrintable(error));
      const QString which = QStringLiteral("trial %1 (%2, after command %3, +%4 ms)")
                                .arg(trial)
                                .arg(bare ? "sequence" : "run")
                                .arg(position)
                                .arg(delay);
      QVERIFY2(waitUntil([&] { return stopSent; }, 3000), qPrintable(which));
      if (bare) {
        // Cancelled by the STOP, unless it had already completed (a STOP after the last ACK).
        QVERIFY2(waitUntil([&] { return !upload.isRunning(); }, 1000), qPrintable(which));
      } else {
        QVERIFY2(waitUntil([&] { return finished.count() == 1; }, 5000), qPrintable(which));
        const auto outcome = finished.at(0).at(0).value<RunOutcome>();
        QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
        QVERIFY2(outcome.message.contains(QStringLiteral("E-STOP")), qPrintable(outcome.message));
      }
      // The device: stopped, latched by the e-stop, and it stays so.
      QVERIFY2(waitUntil([&] { return sim->device().latch() == proto::FaultCode::kEstop; }, 1000),
               qPrintable(which));
      waitUntil([] { return false; }, 5);  // 0.5 s of device time
      QVERIFY2(sim->device().mode() == proto::Mode::kIdle, qPrintable(which));
      QCOMPARE(sim->board().duty(), 0.0f);
      QVERIFY(!sim->board().bridgeEnabled());
      // Nothing that moves the motor was sent after the STOP: the device never refused one.
      QVERIFY2(latchedRefusals == 0, qPrintable(which));
      // Re-arm for the next trial once the wheel is at rest.
      QVERIFY(waitUntil(
          [&] {
            if (sim->device().latch() == proto::FaultCode::kNone) return true;
            link.send(proto::ClearFault{});
            return false;
          },
          3000));
    }
    for (int p = 0; p < 7; ++p) QVERIFY2(positionsSeen[p] >= 8, qPrintable(QString::number(p)));
  }
};

QTEST_GUILESS_MAIN(TestEstopRace)
#include "test_estop_race.moc"
