// The rig's geometry from the host (app/link/rig_geometry): a plant with another wheel (0.05 m,
// 4096 counts/rev) lands a 1 m step on 1 m by the encoder and by the plant's truth through
// SimLink; RigGeometrySync sends SET_RIG on HELLO, again when idle after a refusal while
// driving, and names a bad value; motorlab-cli takes it from --plant or --wheel-radius and
// --counts-per-rev.
#include <QFile>
#include <QJsonDocument>
#include <QJsonObject>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>
#include <cmath>

#include "app/link/rig_geometry.hpp"
#include "app/link/sim_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "app/workflow/workflow.hpp"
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

class TestRigGeometry : public QObject {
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

  void theSyncSendsOnHelloRetriesWhenIdleAndNamesARefusedField() {
    SimLink link;
    link.setTimeScale(25.0);
    RigGeometrySync sync;
    QSignalSpy state(&sync, &RigGeometrySync::stateChanged);
    sync.setGeometry(proto::SetRig{0.05f, 4096});
    QVERIFY(link.open());
    sync.setLink(&link);
    QTRY_VERIFY_WITH_TIMEOUT(sync.inForce(), 3000);
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.05f, 4096}));
    // The GET_INFO after the ACK: the link's device info shows the geometry in force.
    QTRY_COMPARE_WITH_TIMEOUT(link.deviceInfo().wheelRadius, 0.05f, 2000);

    // Driving: refused by the device, kept pending, sent again once it is idle.
    QVERIFY(link.send(proto::SetMode{proto::Mode::kOpenLoop, 20.0f}) >= 0);
    QTRY_COMPARE_WITH_TIMEOUT(link.device()->device().mode(), proto::Mode::kOpenLoop, 2000);
    sync.setGeometry(proto::SetRig{0.1f, 2000});
    QTRY_VERIFY_WITH_TIMEOUT(sync.waitingForIdle(), 2000);
    QVERIFY(!sync.inForce());
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.05f, 4096}));
    QVERIFY(link.send(proto::SetMode{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(sync.inForce(), 3000);
    QCOMPARE(link.device()->device().rig(), (proto::SetRig{0.1f, 2000}));

    // Out of range: refused before it is sent, the field and its range named.
    state.clear();
    sync.setGeometry(proto::SetRig{3.0f, 2000});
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
};

QTEST_GUILESS_MAIN(TestRigGeometry)
#include "test_rig_geometry.moc"
