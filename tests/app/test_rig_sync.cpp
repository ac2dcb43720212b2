// The rig from the host (app/link/rig_sync): a plant with another wheel (0.05 m, 4096
// counts/rev) lands a 1 m step on 1 m by the encoder and by the plant's truth through SimLink; on
// cart_18v's sensors (90 mV/A, a 1:8 divider) an identification experiment's current and supply
// are the plant's own; RigSync sends SET_RIG on HELLO, again when idle after a refusal while
// driving, and names a bad value; motorlab-cli takes it from --plant or its rig options and
// names a bad one.
#include <QFile>
#include <QJsonDocument>
#include <QJsonObject>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>
#include <algorithm>
#include <cmath>

#include "app/link/rig_sync.hpp"
#include "app/link/sim_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "app/workflow/workflow.hpp"
#include "core/plant/preset_json.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "firmware/rig_model.hpp"
#include "run_program.hpp"

using namespace motorlab::app;
namespace proto = motorlab::protocol;
using motorlab::test::cli;
using motorlab::test::Run;

namespace {

motorlab::plant::PlantParams<double> smallWheel() {
  motorlab::plant::PlantParams<double> p;
  p.wheelRadius = 0.05;
  p.countsPerRev = 4096;
  return p;
}

// resources/plants/default.json with another wheel and encoder, written into dir.
QString smallWheelPreset(const QTemporaryDir& dir) {
  QFile in(QStringLiteral(MOTORLAB_SOURCE_DIR "/resources/plants/default.json"));
  if (!in.open(QIODevice::ReadOnly)) return {};
  QJsonObject preset = QJsonDocument::fromJson(in.readAll()).object();
  QJsonObject plant = preset["plant"].toObject();
  plant["wheelRadius"] = 0.05;
  plant["countsPerRev"] = 4096;
  preset["plant"] = plant;
  preset["name"] = "small wheel";
  const QString path = dir.filePath("small_wheel.json");
  QFile out(path);
  if (!out.open(QIODevice::WriteOnly)) return {};
  out.write(QJsonDocument(preset).toJson());
  return path;
}

}  // namespace

class TestRigSync : public QObject {
  Q_OBJECT

 private slots:
  // GIVEN the simulated device on a 0.05 m wheel with a 4096 counts/rev encoder and the rig's
  // linear physics seen through that wheel, WHEN a 1 m step runs with the encoder-corrected
  // estimate, THEN the encoder in metres and the plant's true position both end at 1 m.
  void aOneMetreStepOnASmallerWheelLandsOnOneMetreThroughSimLink() {
    std::unique_ptr<DeviceLink> link;
    const auto plant = smallWheel();
    const workflow::Step s = workflow::connectDevice(QStringLiteral("sim:25"), link, 3000, &plant);
    QVERIFY2(s.ok(), qPrintable(s.message));
    QCOMPARE(link->deviceInfo().wheelRadius, 0.05f);
    QCOMPARE(link->deviceInfo().countsPerRev, 4096u);
    auto* sim = static_cast<SimLink*>(link.get());
    const double start = sim->device()->board().plant().position();

    RunRecorder run(link.get());
    QSignalSpy done(&run, &RunRecorder::finished);
    TrackPlan plan;
    plan.model = motorlab::test::rigLinearModel();
    plan.model.C *= 0.05 / 0.13;  // x = r θ, v = r ω on the smaller wheel
    plan.estimator.kind = proto::EstimatorKind::kKalman;
    plan.reference.amplitude = 1.0f;
    plan.duration = 10.0;
    QTemporaryDir dir;
    QString error;
    QVERIFY2(run.startTracking(plan, dir.filePath("step.csv"), {}, error), qPrintable(error));
    QVERIFY(done.wait(15000));
    QCOMPARE(done.at(0).at(0).value<RunOutcome>().status, RunOutcome::Status::kCompleted);
    const proto::Telemetry& last = run.samples().back();
    QVERIFY2(std::abs(last.measuredPosition - 1.0f) < 0.02f,
             qPrintable(QString::number(last.measuredPosition)));
    const double truth = sim->device()->board().plant().position() - start;
    QVERIFY2(std::abs(truth - 1.0) < 0.02, qPrintable(QString::number(truth)));
  }

  // GIVEN resources/plants/cart_18v.json (a 90 mV/A current sensor about 1.5 V, a 1:8 supply
  // divider, 0.06 A of noise a conversion) on the simulated device, WHEN the replication's
  // identification experiment (random PWM 40..60 %, held 5..25 samples) runs before any
  // SET_ESTIMATOR, THEN TELEMETRY's current and supply are the plant's own: each sample against
  // the plant's true current and supply averaged over the same period's conversions. The bound,
  // 0.02 A mean absolute error (0.1 V for the supply), is twice what the sensor's noise leaves in
  // a period's mean (0.06 A / sqrt(20 conversions) = 0.013 A std, 0.011 A mean absolute; a code's
  // 8 mA of quantisation adds under 1 mA); read with the default 45 mV/A the current is twice the
  // truth, off by its mean magnitude (about 4.5 A here), and the supply 22.5 V for 18 V. Periods
  // beyond 90 % of the sensor's range (1.5 V / 0.09 V/A = 16.7 A, reached at the reversals) are
  // left out, as the armature fit leaves them out: their conversions clip.
  void anExperimentsCurrentOnCart18vIsThePlantsArmatureCurrent() {
    const auto preset =
        motorlab::plant::loadPreset(MOTORLAB_SOURCE_DIR "/resources/plants/cart_18v.json");
    QVERIFY2(preset.ok(), preset.ok() ? "" : preset.error().message.c_str());
    const auto plant = preset.value().params;
    std::unique_ptr<DeviceLink> link;
    // Real time: SimLink advances the device a few ms a turn, so most samples arrive before the
    // plant has finished the next period and its truth for the sample is still there to read.
    const workflow::Step s = workflow::connectDevice(QStringLiteral("sim:1"), link, 3000, &plant);
    QVERIFY2(s.ok(), qPrintable(s.message));
    QCOMPARE(link->deviceInfo().currentGain, 0.09f);
    QCOMPARE(link->deviceInfo().supplyRatio, 0.125f);
    auto* sim = static_cast<SimLink*>(link.get());
    auto& board = sim->device()->board();
    double currentError = 0, supplyError = 0, magnitude = 0, worst = 0;
    int compared = 0;
    QObject::connect(link.get(), &DeviceLink::telemetryReceived, link.get(),
                     [&](const proto::Telemetry& t) {
                       if (t.mode != proto::Mode::kExcitation) return;
                       // The truth of the period before t, until the plant ends the next one.
                       if (board.timeUs() >= t.timeUs + 20000) return;
                       if (std::abs(board.plant().sampledCurrent()) > 0.9 * 1.5 / 0.09) return;
                       const double error = std::abs(t.current - board.plant().sampledCurrent());
                       currentError += error;
                       worst = std::max(worst, error);
                       supplyError += std::abs(t.supply - board.plant().sampledSupply());
                       magnitude += std::abs(board.plant().sampledCurrent());
                       ++compared;
                     });
    proto::StartExcitation ex;  // the replication's random PWM, 6 s of it
    ex.minAmplitude = 40.0f;
    ex.amplitude = 60.0f;
    ex.holdMin = 5;
    ex.holdMax = 25;
    ex.duration = 6.0f;
    QTemporaryDir dir;
    const workflow::Step run = workflow::runExperiment(*link, ex, dir.filePath("pwm.csv"), {});
    QVERIFY2(run.ok(), qPrintable(run.message));
    qInfo(
        "%d samples compared: mean |current| %.3f A, mean abs error current %.4f A (worst "
        "%.4f A), supply %.4f V",
        compared, magnitude / compared, currentError / compared, worst, supplyError / compared);
    QVERIFY2(compared >= 60, qPrintable(QString::number(compared)));  // of 300, fewer clipped
    QVERIFY2(magnitude / compared > 2.0, qPrintable(QString::number(magnitude / compared)));
    QVERIFY2(currentError / compared < 0.02, qPrintable(QString::number(currentError / compared)));
    QVERIFY2(supplyError / compared < 0.1, qPrintable(QString::number(supplyError / compared)));
  }

  void theSyncSendsOnHelloRetriesWhenIdleAndNamesARefusedField() {
    SimLink link;
    link.setTimeScale(25.0);
    RigSync sync;
    QSignalSpy state(&sync, &RigSync::stateChanged);
    sync.setRig(proto::SetRig{0.05f, 4096});
    QVERIFY(link.open());
    sync.setLink(&link);
    QTRY_VERIFY_WITH_TIMEOUT(sync.inForce(), 3000);
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.05f, 4096}));
    // The GET_INFO after the ACK: the link's device info shows the geometry in force.
    QTRY_COMPARE_WITH_TIMEOUT(link.deviceInfo().wheelRadius, 0.05f, 2000);

    // Driving: refused by the device, kept pending, sent again once it is idle.
    QVERIFY(link.send(proto::SetMode{proto::Mode::kOpenLoop, 20.0f}) >= 0);
    QTRY_COMPARE_WITH_TIMEOUT(link.device()->device().mode(), proto::Mode::kOpenLoop, 2000);
    sync.setRig(proto::SetRig{0.1f, 2000});
    QTRY_VERIFY_WITH_TIMEOUT(sync.waitingForIdle(), 2000);
    QVERIFY(!sync.inForce());
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.05f, 4096}));
    QVERIFY(link.send(proto::SetMode{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(sync.inForce(), 3000);
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.1f, 2000}));

    // Out of range: refused before it is sent, the field and its range named.
    state.clear();
    sync.setRig(proto::SetRig{3.0f, 2000});
    QVERIFY(!sync.inForce());
    QVERIFY(!state.isEmpty());
    const QString why = state.last().at(1).toString();
    QVERIFY2(why.contains("wheelRadius") && why.contains("0.005 < wheelRadius <= 2"),
             qPrintable(why));
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.1f, 2000}));
  }

  void theCliTellsTheDeviceThePlantsOrTheGivenGeometry() {
    QTemporaryDir dir;
    const QString preset = smallWheelPreset(dir);
    QVERIFY(!preset.isEmpty());
    Run r = cli({"--json", "info", "--device", "sim", "--plant", preset}, 30000);
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QJsonObject info = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(info["wheel_radius_m"].toDouble(), static_cast<double>(0.05f));
    QCOMPARE(info["counts_per_rev"].toInt(), 4096);

    r = cli({"--json", "info", "--device", "sim", "--wheel-radius=0.2", "--counts-per-rev", "1000"},
            30000);
    QVERIFY2(r.code == 0, qPrintable(r.err));
    info = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(info["wheel_radius_m"].toDouble(), static_cast<double>(0.2f));
    QCOMPARE(info["counts_per_rev"].toInt(), 1000);

    r = cli({"info", "--device", "sim", "--wheel-radius", "3"}, 30000);
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--wheel-radius"), qPrintable(r.err));
    r = cli({"info", "--device", "sim", "--counts-per-rev", "2.5"}, 30000);
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--counts-per-rev"), qPrintable(r.err));
  }

  // The sensors' constants: --plant's (cart_18v's 0.09 V/A, 1:8) unless told, any one given
  // over the others; a value outside SET_RIG's ranges exits 64 naming its option.
  void theCliTellsTheDeviceThePlantsOrTheGivenSensors() {
    const QString cart = QStringLiteral(MOTORLAB_SOURCE_DIR "/resources/plants/cart_18v.json");
    Run r = cli({"--json", "info", "--device", "sim", "--plant", cart}, 30000);
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QJsonObject info = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(info["current_gain_v_per_a"].toDouble(), static_cast<double>(0.09f));
    QCOMPARE(info["current_offset_v"].toDouble(), static_cast<double>(1.5f));
    QCOMPARE(info["supply_ratio"].toDouble(), static_cast<double>(0.125f));
    QCOMPARE(info["counts_per_rev"].toInt(), 1000);

    r = cli({"--json", "info", "--device", "sim", "--plant", cart, "--current-gain", "0.066",
             "--current-offset=2.5", "--supply-ratio", "0.0909"},
            30000);
    QVERIFY2(r.code == 0, qPrintable(r.err));
    info = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(info["current_gain_v_per_a"].toDouble(), static_cast<double>(0.066f));
    QCOMPARE(info["current_offset_v"].toDouble(), static_cast<double>(2.5f));
    QCOMPARE(info["supply_ratio"].toDouble(), static_cast<double>(0.0909f));
    QCOMPARE(info["counts_per_rev"].toInt(), 1000);  // the others still --plant's

    for (const QStringList& bad :
         {QStringList{"--current-gain", "0"}, QStringList{"--current-gain", "-0.09"},
          QStringList{"--current-gain", "1e-50"}, QStringList{"--current-offset", "nan"},
          QStringList{"--current-offset", "1e40"}, QStringList{"--supply-ratio", "0"},
          QStringList{"--supply-ratio", "1.5"}, QStringList{"--supply-ratio", "abc"}}) {
      r = cli(QStringList{"info", "--device", "sim"} + bad, 30000);
      QVERIFY2(r.code == 64, qPrintable(bad.join(' ') + ": " + r.err));
      QVERIFY2(r.err.contains(bad.front()), qPrintable(bad.join(' ') + ": " + r.err));
    }
  }
};

QTEST_GUILESS_MAIN(TestRigSync)
#include "test_rig_sync.moc"
