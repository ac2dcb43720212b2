// Experiments and tracking runs on the simulated device, recorded into a session folder.
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>
#include <algorithm>
#include <cmath>

#include "app/link/sim_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "app/session/session.hpp"
#include "app/workflow/recordings.hpp"
#include "app/workflow/workflow.hpp"
#include "core/ident/dataset.hpp"
#include "core/plant/plant.hpp"
#include "core/signal/excitation.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "firmware/rig_model.hpp"

using namespace motorlab::app;
namespace proto = motorlab::protocol;

namespace {
// Opens the simulated device at a time scale and waits for its HELLO_ACK.
bool openSim(SimLink& link, double timeScale) {
  link.setTimeScale(timeScale);
  QSignalSpy hello(&link, &DeviceLink::helloReceived);
  return link.open() && hello.wait(2000);
}

// A 4 s step on the rig's model with the `current` estimator and the rig's armature constants
// (DESIGN.md: R 0.6 ohm, L 1.5 mH, Ke 0.504 V s/rad on the 0.13 m wheel).
TrackPlan currentPlan() {
  TrackPlan plan;
  plan.model = motorlab::test::rigLinearModel();
  plan.duration = 4.0;
  plan.estimator.kind = proto::EstimatorKind::kCurrent;
  plan.estimator.resistance = 0.6f;
  plan.estimator.inductance = 1.5e-3f;
  plan.estimator.backEmf = 0.504f / 0.13f;
  plan.estimator.deadBand = 2.0f;
  plan.estimator.frictionPositive = 2.48f;
  plan.estimator.frictionNegative = -2.48f;
  return plan;
}
}  // namespace

class TestRuns : public QObject {
  Q_OBJECT

 private slots:
  void experimentIsRecordedAndReadsBackAsADataset() {
    QTemporaryDir dir;
    Session session;
    QString error;
    QVERIFY2(session.create(dir.path(), "test", error), qPrintable(error));
    SimLink link;
    QVERIFY(openSim(link, 25.0));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    proto::StartExcitation ex;
    ex.seed = 99;
    ex.duration = 20.0f;
    const QString path = session.newPath("experiment", "random-pwm", "csv");
    QVERIFY2(run.startExperiment(ex, path, {{"plant", "default"}}, error), qPrintable(error));
    QVERIFY(done.wait(10000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kCompleted);
    QCOMPARE(outcome.rows, 1000);
    QVERIFY(session.add("experiment", path, "random PWM, 20 s", error));

    const auto data = motorlab::ident::readCsv(path.toStdString());
    QVERIFY2(data.ok(), data.ok() ? "" : data.error().message.c_str());
    QCOMPARE(data.value().size(), 1000);
    QCOMPARE(data.value().nu(), 1);
    QCOMPARE(data.value().ny(), 2);
    QCOMPARE(data.value().ts, 0.02);
    QVERIFY(data.value().meta("seed") != nullptr && *data.value().meta("seed") == "99");
    motorlab::signal::ExcitationSpec<float> spec;
    spec.seed = 99;
    spec.duration = 20.0f;
    motorlab::signal::Excitation<float> expected;
    QVERIFY(expected.reset(spec).ok());
    for (int k = 0; k < 1000; ++k) QCOMPARE(data.value().u(0, k), static_cast<double>(expected.next()));
    // The wheel moved, and the recorded position is the encoder's.
    QVERIFY(data.value().y.row(0).cwiseAbs().maxCoeff() > 0.5);

    // The bridge's readings beside the motion (TELEMETRY's current and supply): the default
    // rig's 24 V supply (no droop) within the ADC's step (3 V / 4096 / 0.1 = 7.3 mV), and a
    // current that flows the way the armature's voltage drives it: wherever the duty was held
    // for the period it is the mean over (and the two before, past the electrical transient)
    // and the bridge's voltage less the back-EMF, 24 V · u / 100 − Ke · v / r, is more than
    // 2 V either way (far beyond the 2 % dead band's 0.48 V), the current has its sign.
    motorlab::app::workflow::TelemetryRecording rec;
    QVERIFY2(motorlab::app::workflow::readTelemetryRecording(path, rec, error), qPrintable(error));
    QCOMPARE(rec.samples.size(), std::size_t{1000});
    const motorlab::plant::PlantParams<double> rig;
    int judged = 0;
    for (std::size_t k = 3; k < rec.samples.size(); ++k) {
      const auto& t = rec.samples[k];
      QVERIFY2(std::abs(t.supply - 24.0f) < 0.0074f, qPrintable(QString::number(t.supply)));
      const float u = rec.samples[k - 1].u;
      if (rec.samples[k - 2].u != u || rec.samples[k - 3].u != u) continue;
      const double drive = 24.0 * u / 100.0 - rig.Ke * t.measuredSpeed / rig.wheelRadius;
      if (std::abs(drive) < 2.0) continue;
      ++judged;
      QVERIFY2(
          drive * t.current > 0,
          qPrintable(QStringLiteral("sample %1: %2 V, %3 A").arg(k).arg(drive).arg(t.current)));
    }
    QVERIFY2(judged > 300, qPrintable(QString::number(judged)));  // not a vacuous check

    Session reopened;
    QVERIFY2(reopened.open(dir.path(), error), qPrintable(error));
    QCOMPARE(reopened.entries().size(), 1);
    QCOMPARE(reopened.entries()[0].path, QStringLiteral("experiments/random-pwm-001.csv"));
  }

  // A recording without the current and supply columns (before them, or from a board without
  // sensing) still loads, the readings NaN (not sensed); one with them reads them back.
  void recordingsWithAndWithoutTheBridgesReadings() {
    QTemporaryDir dir;
    QString error;
    proto::Telemetry t;
    t.sampleIndex = 7;
    t.u = 40.0f;
    t.measuredPosition = 0.25f;
    t.current = 1.5f;
    t.supply = 23.5f;
    for (const bool sensing : {false, true}) {
      const QString path = dir.filePath(sensing ? "with.csv" : "without.csv");
      {
        RecordingWriter w;
        QVERIFY2(w.open(path, telemetryColumns(sensing), 0.02, {}, error), qPrintable(error));
        QVERIFY2(w.append(telemetryRow(t, 7, 0.02, sensing), error), qPrintable(error));
      }
      motorlab::app::workflow::TelemetryRecording rec;
      QVERIFY2(motorlab::app::workflow::readTelemetryRecording(path, rec, error),
               qPrintable(error));
      QCOMPARE(rec.samples.size(), std::size_t{1});
      QCOMPARE(rec.samples[0].measuredPosition, 0.25f);
      if (sensing) {
        QCOMPARE(rec.samples[0].current, 1.5f);
        QCOMPARE(rec.samples[0].supply, 23.5f);
      } else {
        QVERIFY(std::isnan(rec.samples[0].current) && std::isnan(rec.samples[0].supply));
      }
    }
    proto::Telemetry unsensed = t;
    unsensed.current = std::nanf("");
    QVERIFY(hasSensing(t));
    QVERIFY(!hasSensing(unsensed));
  }

  void linkLossMidExperimentKeepsEveryRowReceived() {
    QTemporaryDir dir;
    SimLink link;
    QVERIFY(openSim(link, 10.0));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    proto::StartExcitation ex;
    ex.duration = 60.0f;
    QString error;
    const QString path = dir.filePath("cut.csv");
    QVERIFY(run.startExperiment(ex, path, {}, error));
    QTRY_VERIFY_WITH_TIMEOUT(run.samples().size() > 100, 5000);
    link.setCommLost(true);
    QVERIFY(done.wait(3000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
    QCOMPARE(outcome.message, QStringLiteral("link lost"));
    QCOMPARE(outcome.rows, static_cast<qint64>(run.samples().size()));
    const auto data = motorlab::ident::readCsv(path.toStdString());
    QVERIFY(data.ok());
    QCOMPARE(static_cast<qint64>(data.value().size()), outcome.rows);
    // The device stopped the motor on its own.
    QTRY_COMPARE_WITH_TIMEOUT(link.device()->board().duty(), 0.0f, 2000);
  }

  void trackingRunLandsAndANackFailsTheRunWithTheReason() {
    QTemporaryDir dir;
    SimLink link;
    QVERIFY(openSim(link, 25.0));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    TrackPlan plan;
    plan.model = motorlab::test::rigLinearModel();
    plan.duration = 8.0;
    QString error;
    QVERIFY2(run.startTracking(plan, dir.filePath("step.csv"), {}, error), qPrintable(error));
    QVERIFY(done.wait(10000));
    auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kCompleted);
    QCOMPARE(outcome.rows, 400);
    QVERIFY(std::abs(run.samples().back().estimatedPosition - 2.0f) < 0.02f);
    QVERIFY(std::abs(run.samples().back().measuredPosition - 2.0f) < 0.15f);
    QTRY_COMPARE_WITH_TIMEOUT(link.device()->device().mode(), proto::Mode::kIdle, 2000);

    // A model so unstable that the device's float MPC cannot predict it over Np: every field
    // passes the host's check, the device refuses it (its MPC, loaded by the first run, is
    // rebuilt on the new model as it arrives).
    plan.model.A *= 5.0;
    done.clear();
    QVERIFY(run.startTracking(plan, dir.filePath("bad.csv"), {}, error));
    QVERIFY(done.wait(5000));
    outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
    QVERIFY2(outcome.message.contains("the device refused SET_MODEL") &&
                 outcome.message.contains("not finite"),
             qPrintable(outcome.message));
    QCOMPARE(link.device()->board().duty(), 0.0f);
    // R = 0 is refused before it is sent, with the field and the rule.
    plan.model = motorlab::test::rigLinearModel();
    plan.mpc.rWeight = 0.0f;
    done.clear();
    QVERIFY(run.startTracking(plan, dir.filePath("bad2.csv"), {}, error));
    QVERIFY(done.wait(5000));
    outcome = done.at(0).at(0).value<RunOutcome>();
    QVERIFY2(outcome.message == QStringLiteral("cannot send SET_MPC: rWeight = 0: R > 0"),
             qPrintable(outcome.message));
  }

  // A `current` run calibrates at rest first (151 periods flagged): the run's planned length, its
  // sample 0 and its reference's t = 0 come after that, as on the device and in the harness.
  // Counted from the first flagged sample, a 4 s step kept 1 s of run.
  void aCurrentRunsCalibrationAtRestIsNotPartOfTheRun() {
    QTemporaryDir dir;
    SimLink link;
    QVERIFY(openSim(link, 25.0));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    TrackPlan plan = currentPlan();
    plan.reference.amplitude = 0.5f;
    QString error;
    QVERIFY2(run.startTracking(plan, dir.filePath("current.csv"), {}, error), qPrintable(error));
    QVERIFY(done.wait(10000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kCompleted);
    QCOMPARE(outcome.rows, 200);
    for (const proto::Telemetry& t : run.samples())
      QCOMPARE(t.statusFlags & proto::flags::kCalibrating, 0);
    // The first row is the run's first period: the wheel at rest, the step's reference applied.
    QCOMPARE(run.samples().front().reference, 0.5f);
    QVERIFY(std::abs(run.samples().back().measuredPosition - 0.5f) < 0.05f);
  }

  // A sensor whose zero sits on the ADC's rail (3 V into the 3 V ADC): the device's calibration
  // at rest refuses it and stops, and the run's failure names the clipped sensor, not only the
  // estimate's fault.
  void aCurrentRunOnASensorAtTheAdcsRailFailsNamingTheClip() {
    QTemporaryDir dir;
    SimLink link;
    motorlab::plant::PlantParams<double> railed;
    railed.currentSenseOffset = 3.0;
    link.setPlantParams(railed);
    QVERIFY(openSim(link, 25.0));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    TrackPlan plan = currentPlan();
    QString error;
    QVERIFY2(run.startTracking(plan, dir.filePath("railed.csv"), {}, error), qPrintable(error));
    QVERIFY(done.wait(10000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
    QVERIFY2(outcome.message.startsWith("device fault: estimate not finite") &&
                 outcome.message.contains("current sensor read the ADC's rail in the calibration"),
             qPrintable(outcome.message));
  }

  // The operator is told of the flagged periods of a run: the duty limited and the current
  // clipped, counted in the metrics and said in words (the CLI's track and the Track page).
  void theMetricsCountTheFlaggedPeriodsAndSayWhatTheyMean() {
    std::vector<proto::Telemetry> samples(10);
    samples[2].statusFlags = proto::flags::kCurrentClipped | proto::flags::kModelLoaded;
    samples[3].statusFlags = proto::flags::kCurrentClipped | proto::flags::kDutyLimited;
    samples[7].statusFlags = proto::flags::kDutyLimited;
    samples[8].statusFlags = proto::flags::kDutyLimited;
    proto::SetReference step;
    step.amplitude = 1.0f;
    const QJsonObject m = workflow::trackingMetrics(samples, step, 0.02);
    QCOMPARE(m["current_clipped_periods"].toInt(), 2);
    QCOMPARE(m["duty_limited_periods"].toInt(), 3);
    const QStringList warnings = workflow::runWarnings(m);
    QCOMPARE(warnings.size(), 2);
    QVERIFY2(warnings[0].startsWith("the duty was limited in 3 of 10 periods"),
             qPrintable(warnings[0]));
    QVERIFY2(warnings[1].startsWith("the current sensor read the ADC's rail in 2 of 10 periods"),
             qPrintable(warnings[1]));
    QVERIFY(workflow::runWarnings(
                workflow::trackingMetrics(std::vector<proto::Telemetry>(5), step, 0.02))
                .isEmpty());
  }

  void aRunThatGetsAFaultRecordsTheCoastDownUntilTheWheelIsAtRest() {
    QTemporaryDir dir;
    SimLink link;
    QVERIFY(openSim(link, 25.0));
    QSignalSpy acks(&link, &DeviceLink::ackReceived);
    QVERIFY(link.send(proto::SetLimits{0.5f, 0.0f}) >= 0);  // a 2 m step leaves a 0.5 m window
    QVERIFY(acks.wait(2000));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    TrackPlan plan;
    plan.model = motorlab::test::rigLinearModel();
    plan.duration = 10.0;
    QString error;
    QVERIFY2(run.startTracking(plan, dir.filePath("window.csv"), {}, error), qPrintable(error));
    QVERIFY(done.wait(10000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
    QCOMPARE(outcome.message, QStringLiteral("device fault: position window"));
    // The rows go on after the fault (the device idle, u = 0) until the wheel is at rest.
    const auto& samples = run.samples();
    QCOMPARE(outcome.rows, static_cast<qint64>(samples.size()));
    const auto firstIdle = std::find_if(samples.begin(), samples.end(), [](const proto::Telemetry& t) {
      return t.mode == proto::Mode::kIdle;
    });
    QVERIFY(firstIdle != samples.begin() && firstIdle != samples.end());
    QVERIFY(std::abs(firstIdle->measuredSpeed) > 0.1f);  // still turning when it stopped
    QVERIFY(std::distance(firstIdle, samples.end()) >= 5);
    for (auto it = firstIdle; it != samples.end(); ++it) {
      QCOMPARE(it->u, 0.0f);
      QCOMPARE(it->latch, proto::FaultCode::kPositionWindow);
    }
    QVERIFY(std::abs(samples.back().measuredSpeed) < 1e-3f);
    const auto data = motorlab::ident::readCsv(outcome.path.toStdString());
    QVERIFY2(data.ok(), data.ok() ? "" : data.error().message.c_str());
    QCOMPARE(static_cast<qint64>(data.value().size()), outcome.rows);
  }

  void streamedReferenceIsKeptAheadOfTheDeviceBeyondItsBuffer() {
    QTemporaryDir dir;
    SimLink link;
    QVERIFY(openSim(link, 25.0));
    RunRecorder run(&link);
    QSignalSpy done(&run, &RunRecorder::finished);
    TrackPlan plan;
    plan.model = motorlab::test::rigLinearModel();
    plan.duration = 12.0;
    // 0 for 1 s, then 1.5 m, 600 samples: more than twice the device's 256-sample buffer.
    plan.setpoints.assign(600, 1.5f);
    std::fill(plan.setpoints.begin(), plan.setpoints.begin() + 50, 0.0f);
    QString error;
    QVERIFY2(run.startTracking(plan, dir.filePath("streamed.csv"), {}, error), qPrintable(error));
    QVERIFY(done.wait(10000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kCompleted);
    QCOMPARE(outcome.rows, 600);
    const auto& s = run.samples();
    QCOMPARE(s[49].reference, 0.0f);
    QCOMPARE(s[50].reference, 1.5f);
    QCOMPARE(s[599].reference, 1.5f);
    QCOMPARE(link.device()->device().counters().underruns, 0u);
    QVERIFY(std::abs(s.back().estimatedPosition - 1.5f) < 0.02f);

    // A reference sample that is not a number is refused before anything is sent.
    plan.setpoints[300] = std::nanf("");
    QVERIFY(!run.startTracking(plan, dir.filePath("nan.csv"), {}, error));
    QCOMPARE(error, QStringLiteral("streamed reference sample 300 is not a finite number"));
  }

  void commandSequenceStopsAtTheRefusedCommand() {
    SimLink link;
    QVERIFY(openSim(link, 10.0));
    CommandSequence seq(&link);
    QSignalSpy failed(&seq, &CommandSequence::failed);
    QSignalSpy acked(&seq, &CommandSequence::commandAcked);
    seq.add(proto::SetTelemetry{});
    seq.add(proto::SetMpc{});  // no model on the device yet: refused
    proto::SetMode open;
    open.mode = proto::Mode::kOpenLoop;
    open.duty = 30.0f;
    seq.add(open);
    QString error;
    QVERIFY2(seq.start(error), qPrintable(error));
    QVERIFY(failed.wait(3000));
    QCOMPARE(failed.at(0).at(0).toString(), QStringLiteral("the device refused SET_MPC: wrong mode"));
    QCOMPARE(acked.size(), 1);
    QCOMPARE(acked.at(0).at(0).toString(), QStringLiteral("SET_TELEMETRY"));
    QVERIFY(!seq.isRunning());
    // The open-loop command after the refusal never went out.
    QTest::qWait(200);
    QCOMPARE(link.device()->device().mode(), proto::Mode::kIdle);
    QCOMPARE(link.device()->board().duty(), 0.0f);
  }
};

QTEST_GUILESS_MAIN(TestRuns)
#include "test_runs.moc"
