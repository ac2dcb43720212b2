// The Track page (with the Control page for the controller) offscreen on the simulated device,
// faster than real time, with a model identified in the test from a random-PWM experiment:
// a 2 m step lands within 0.1 m of the encoder and its run is in the session; a link cut
// mid-run is shown within 1 s and the rows already received load back; live tuning while
// tracking: an edit shows the new design's gains and preview and sends nothing, Apply sends
// exactly the previewed design without a duty step beyond the Δu limit, Revert restores the
// device and the display, Undo brings the edit back unsent; a custom CSV reference is streamed
// and followed; while the device is latched after STOP nothing starts until Clear.
#include <qcustomplot.h>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QFile>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>
#include <QTextStream>
#include <cmath>
#include <memory>

#include "app/files/controller_file.hpp"
#include "app/link/control_period.hpp"
#include "app/link/sim_link.hpp"
#include "app/workflow/design_preview.hpp"
#include "app/workflow/recordings.hpp"
#include "app/workflow/workflow.hpp"
#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"
#include "core/protocol/estimator_names.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "identified_model.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/pages/track_page.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/workspace.hpp"
#include "ui_test_util.hpp"

using motorlab::app::RunOutcome;
using motorlab::ui::ControlPage;
using motorlab::ui::LinkManager;
using motorlab::ui::TrackPage;
using motorlab::ui::Workspace;
namespace proto = motorlab::protocol;
using motorlab::test::find;
using motorlab::test::connectSim;


class TestTrackPage : public QObject {
  Q_OBJECT

  QTemporaryDir m_dir;
  std::unique_ptr<motorlab::ident::ModelFile> m_model;

  // Workspace with the identified model, a link at `scale`, and the controller the Control page
  // uploaded (Table 1 unless changed by `tune`).
  struct Rig {
    std::unique_ptr<Workspace> ws = std::make_unique<Workspace>();
    std::unique_ptr<LinkManager> links = std::make_unique<LinkManager>();
    std::unique_ptr<ControlPage> control;
    std::unique_ptr<TrackPage> track;
  };
  template <typename Tune>
  bool makeRig(Rig& rig, const char* name, double scale, Tune tune) {
    QString error;
    if (!rig.ws->createSession(m_dir.filePath(QString::fromLatin1(name)), QString::fromLatin1(name),
                               error))
      return false;
    rig.ws->setModel(*m_model, QString());
    rig.control = std::make_unique<ControlPage>(*rig.links, *rig.ws);
    rig.track = std::make_unique<TrackPage>(*rig.links, *rig.ws);
    if (!connectSim(*rig.links, scale)) return false;
    tune(*rig.control);
    // Upload sends the previewed design: wait for the preview of these settings.
    if (!QTest::qWaitFor([&] { return rig.control->previewCurrent(); }, 30000)) {
      qWarning("no preview of the settings within 30 s");
      return false;
    }
    QSignalSpy answered(rig.control.get(), &ControlPage::deviceAnswered);
    if (!rig.control->upload(&error)) {
      qWarning("upload: %s", qPrintable(error));
      return false;
    }
    return answered.wait(5000) && answered.at(0).at(0).toBool();
  }
  bool makeRig(Rig& rig, const char* name, double scale) {
    return makeRig(rig, name, scale, [](ControlPage&) {});
  }

 private slots:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QVERIFY(m_dir.isValid());
    m_model = std::make_unique<motorlab::ident::ModelFile>();
    QString error;
    QVERIFY2(motorlab::test::identifyRigModel(m_dir.path(), *m_model, error), qPrintable(error));
  }

  void settingsPersistAndStartIsRefusedWithoutAController() {
    Workspace ws;
    LinkManager links;
    QSettings settings(m_dir.filePath(QStringLiteral("track.ini")), QSettings::IniFormat);
    {
      TrackPage page(links, ws);
      page.setReference(TrackPage::Reference::kSquare);
      page.setAmplitude(1.5);
      page.setDuration(22.0);
      page.setEstimator(proto::EstimatorKind::kFriction);
      page.setFriction(2.0, 2.5, -2.4);
      page.saveSettings(settings);
    }
    TrackPage page(links, ws);
    page.restoreSettings(settings);
    QCOMPARE(page.reference(), TrackPage::Reference::kSquare);
    QCOMPARE(find<QDoubleSpinBox>(page, "trackAmplitudeSpin")->value(), 1.5);
    QCOMPARE(find<QDoubleSpinBox>(page, "trackDurationSpin")->value(), 22.0);
    QCOMPARE(page.estimator(), proto::EstimatorKind::kFriction);
    QCOMPARE(find<QDoubleSpinBox>(page, "trackFrictionNegativeSpin")->value(), -2.4);
    QString error;
    QVERIFY(!page.startTracking(&error));
    QCOMPARE(error, QStringLiteral("no device connected (Connect page)"));
    QVERIFY(connectSim(links, 10.0));
    QVERIFY(!page.startTracking(&error));
    QCOMPARE(error, QStringLiteral("no model: identify or load one first"));
    ws.setModel(*m_model, QString());
    QVERIFY(!page.startTracking(&error));
    QCOMPARE(error, QStringLiteral("no controller: design one on the Control page and upload it"));
    QVERIFY(find<QLabel>(page, "trackStatus")->text().contains(error));
    QCOMPARE(links.simLink()->device()->device().mode(), proto::Mode::kIdle);
  }

  // After STOP the device is latched: Start says so and a start is refused before a recording
  // is made (it used to leave an empty run in the session and the device's NACK as its story);
  // after Clear it runs.
  void whileStoppedStartIsRefusedUntilClear() {
    Rig rig;
    QVERIFY(makeRig(rig, "latched", 10.0));
    TrackPage& page = *rig.track;
    QVERIFY(rig.links->emergencyStop());
    QTRY_VERIFY_WITH_TIMEOUT(rig.links->link()->deviceLatch() == proto::FaultCode::kEstop, 2000);
    auto* start = find<QPushButton>(page, "startButton");
    QVERIFY(!start->isEnabled());
    const QString why = motorlab::ui::disabledReason(start);
    QVERIFY2(why.startsWith(QStringLiteral("the device is stopped")) &&
                 why.endsWith(QStringLiteral("Clear it first (Ctrl+Shift+R)")),
             qPrintable(why));
    QString error;
    QVERIFY(!page.startTracking(&error));
    QCOMPARE(error, why);
    for (const auto& e : rig.ws->session().entries()) QVERIFY2(e.kind != QLatin1String("run"), qPrintable(e.path));

    QVERIFY(rig.links->link()->send(proto::ClearFault{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(start->isEnabled(), 2000);
    QSignalSpy finished(&page, &TrackPage::trackingFinished);
    page.setDuration(1.0);
    QVERIFY2(page.startTracking(&error), qPrintable(error));
    QVERIFY(finished.wait(10000));
    QCOMPARE(finished.at(0).at(0).value<RunOutcome>().status, RunOutcome::Status::kCompleted);
  }

  void stepLandsAndTheRunIsInTheSession() {
    Rig rig;
    QVERIFY(makeRig(rig, "step", 25.0));
    TrackPage& page = *rig.track;
    QCOMPARE(page.reference(), TrackPage::Reference::kStep);
    QCOMPARE(find<QDoubleSpinBox>(page, "trackAmplitudeSpin")->value(), 2.0);
    page.setDuration(15.0);
    QSignalSpy finished(&page, &TrackPage::trackingFinished);
    QString error;
    QVERIFY2(page.startTracking(&error), qPrintable(error));
    QVERIFY(!page.startTracking(&error));  // one run at a time
    QVERIFY(finished.wait(20000));
    const auto outcome = finished.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kCompleted);
    QCOMPARE(outcome.rows, 750);
    QCOMPARE(find<QProgressBar>(page, "trackProgress")->value(), 1000);
    const double finalError = std::abs(page.samples().back().measuredPosition - 2.0);
    qInfo(
        "step: final error vs encoder %.4f m, overshoot %.1f %%, rise %.2f s, estimate drift %.4f "
        "m",
        finalError, page.metrics()["overshoot_percent"].toDouble(),
        page.metrics()["rise_time_s"].toDouble(), page.metrics()["estimate_drift_m"].toDouble());
    QVERIFY2(finalError <= 0.1, qPrintable(QString::number(finalError)));
    QCOMPARE(page.metrics()["final_error_m"].toDouble(), finalError);
    QVERIFY(page.metrics()["rise_time_s"].toDouble() > 0);
    QVERIFY(find<QLabel>(page, "metricsLabel")->text().contains(QStringLiteral("final error")));
    // The live scopes saw the whole run.
    QCOMPARE(find<motorlab::ui::ScopeWidget>(page, "trackPositionScope")->buffer(2).size(),
             std::size_t{750});
    QCOMPARE(find<motorlab::ui::ScopeWidget>(page, "trackDutyScope")->buffer(0).size(),
             std::size_t{750});

    // In the session's runs/, registered, and a dataset ident::readCsv loads.
    QCOMPARE(outcome.path, page.lastRunPath());
    QVERIFY(outcome.path.startsWith(rig.ws->session().root() + QStringLiteral("/runs/track-step")));
    bool registered = false;
    for (const auto& e : rig.ws->session().entries()) {
      registered = registered || (e.kind == QLatin1String("run") && outcome.path.endsWith(e.path));
    }
    QVERIFY(registered);
    const auto data = motorlab::ident::readCsv(outcome.path.toStdString());
    QVERIFY2(data.ok(), data.ok() ? "" : data.error().message.c_str());
    QCOMPARE(data.value().size(), 750);
    QCOMPARE(data.value().y(0, 749), static_cast<double>(page.samples().back().measuredPosition));
    QTRY_COMPARE_WITH_TIMEOUT(rig.links->simLink()->device()->device().mode(), proto::Mode::kIdle,
                              2000);
  }

  // The page runs the estimator chosen on it, any of the table's, the Control page's by
  // default: on a 0.2 m step the sensorless estimate believes it arrived while the sticking
  // wheel stops about half way (the table: +0.10 m), and the Kalman one follows the
  // encoder.
  void theEstimatorChosenOnThePageIsTheOneThatRuns() {
    Rig rig;
    QVERIFY(makeRig(rig, "estimators", 25.0));
    TrackPage& page = *rig.track;
    auto* combo = find<QComboBox>(page, "trackEstimatorCombo");
    QCOMPARE(combo->count(), static_cast<int>(std::size(proto::kEstimatorNames)));
    for (int i = 0; i < combo->count(); ++i)
      QCOMPARE(combo->itemText(i), QString::fromLatin1(proto::kEstimatorNames[i].name));
    QCOMPARE(page.estimator(), proto::EstimatorKind::kSensorless);  // the Control page's
    QVERIFY(!find<QDoubleSpinBox>(page, "trackDeadBandSpin")->isEnabled());
    page.setEstimator(proto::EstimatorKind::kFriction);
    QVERIFY(find<QDoubleSpinBox>(page, "trackDeadBandSpin")->isEnabled());
    QVERIFY(find<QDoubleSpinBox>(page, "trackFrictionNegativeSpin")->isEnabled());

    page.setAmplitude(0.2);
    page.setDuration(8.0);
    double gap[2] = {0, 0};  // |estimate − encoder| at the end
    const proto::EstimatorKind kinds[] = {proto::EstimatorKind::kSensorless,
                                          proto::EstimatorKind::kKalman};
    for (int i = 0; i < 2; ++i) {
      page.setEstimator(kinds[i]);
      QSignalSpy finished(&page, &TrackPage::trackingFinished);
      QString error;
      QVERIFY2(page.startTracking(&error), qPrintable(error));
      QVERIFY(finished.wait(20000));
      QCOMPARE(finished.at(0).at(0).value<RunOutcome>().status, RunOutcome::Status::kCompleted);
      const auto& last = page.samples().back();
      gap[i] = std::abs(last.estimatedPosition - last.measuredPosition);
      motorlab::app::workflow::TelemetryRecording rec;
      QVERIFY2(motorlab::app::workflow::readTelemetryRecording(page.lastRunPath(), rec, error),
               qPrintable(error));
      QCOMPARE(rec.metadata.value("estimator"),
               QString::fromLatin1(proto::estimatorName(kinds[i])));
      QTRY_COMPARE_WITH_TIMEOUT(rig.links->simLink()->device()->device().mode(), proto::Mode::kIdle,
                                2000);
      QTest::qWait(200);  // the wheel at rest again
    }
    qInfo("0.2 m step, |estimate - encoder| at the end: sensorless %.4f m, kalman %.4f m", gap[0],
          gap[1]);
    QVERIFY2(gap[0] > 0.05, qPrintable(QString::number(gap[0])));
    QVERIFY2(gap[1] < 0.005, qPrintable(QString::number(gap[1])));
  }

  void linkCutMidRunIsShownWithinASecondAndTheRowsLoadBack() {
    Rig rig;
    // 2x real time: the link declares loss after 500 ms of wall time, and a sanitizer build's
    // stalls stay well below that.
    QVERIFY(makeRig(rig, "cut", 2.0));
    TrackPage& page = *rig.track;
    page.setDuration(60.0);
    QSignalSpy finished(&page, &TrackPage::trackingFinished);
    QVERIFY(page.startTracking());
    QTRY_VERIFY_WITH_TIMEOUT(page.samples().size() > 100, 10000);
    QVERIFY(page.isRunning());
    auto* status = find<QLabel>(page, "trackStatus");
    QElapsedTimer shown;
    shown.start();
    rig.links->simLink()->setCommLost(true);
    QTRY_VERIFY2_WITH_TIMEOUT(
        status->text().contains(QStringLiteral("link lost"), Qt::CaseInsensitive),
        qPrintable(status->text()), 1000);
    qInfo("link loss shown after %lld ms: %s", static_cast<long long>(shown.elapsed()),
          qPrintable(status->text()));
    QVERIFY(shown.elapsed() <= 1000);
    QCOMPARE(finished.size(), 1);
    const auto outcome = finished.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
    QCOMPARE(outcome.rows, static_cast<qint64>(page.samples().size()));
    QVERIFY(outcome.rows > 100 && outcome.rows < 3000);
    const auto data = motorlab::ident::readCsv(outcome.path.toStdString());
    QVERIFY2(data.ok(), data.ok() ? "" : data.error().message.c_str());
    QCOMPARE(static_cast<qint64>(data.value().size()), outcome.rows);
    // Registered as a run that ended early, and the device stopped the motor by itself.
    bool registered = false;
    for (const auto& e : rig.ws->session().entries()) {
      registered = registered || (e.kind == QLatin1String("run") &&
                                  e.summary.contains(QStringLiteral("link lost")));
    }
    QVERIFY(registered);
    QTRY_COMPARE_WITH_TIMEOUT(rig.links->simLink()->device()->board().duty(), 0.0f, 2000);
  }

  void liveTuningReachesTheDeviceWithinTheDuLimitAndRevertRestores() {
    // [%/sample] tight enough to bind on this sine (without it the duty moves ~2.4 %/sample)
    constexpr double kDuLimit = 1.5;
    Rig rig;
    QVERIFY(makeRig(rig, "live", 5.0, [&](ControlPage& c) {
      find<QDoubleSpinBox>(c, "duMinSpin")->setValue(-kDuLimit);
      find<QDoubleSpinBox>(c, "duMaxSpin")->setValue(kDuLimit);
    }));
    ControlPage& control = *rig.control;
    TrackPage& track = *rig.track;
    auto* device = &rig.links->simLink()->device()->device();
    QCOMPARE(device->controller().config().duMax[0], static_cast<float>(kDuLimit));
    track.setReference(TrackPage::Reference::kSine);
    track.setDuration(30.0);
    QSignalSpy finished(&track, &TrackPage::trackingFinished);
    QSignalSpy answered(&control, &ControlPage::deviceAnswered);
    QVERIFY(track.startTracking());
    QTRY_VERIFY_WITH_TIMEOUT(track.samples().size() > 150, 5000);  // 3 s into the sine

    const QString runningGains = find<QLabel>(control, "gainsLabel")->text();
    const std::vector<double> runningKy = control.designResult().ky;

    // New weights while running: the edit is designed and previewed, and nothing is sent.
    QSignalSpy previewed(&control, &ControlPage::previewReady);
    find<QDoubleSpinBox>(control, "positionWeightSpin")->setValue(4.0);
    find<QDoubleSpinBox>(control, "speedWeightSpin")->setValue(0.5);
    QVERIFY(!control.previewCurrent());
    QString error;
    QVERIFY(!control.applyLive(&error));  // not before the edit's preview is shown
    QCOMPARE(error, QStringLiteral("the preview of the latest edit is still being computed"));
    QTRY_VERIFY_WITH_TIMEOUT(control.previewCurrent(), 30000);
    QVERIFY(previewed.size() >= 1 && previewed.last().at(0).toBool());
    // The page shows the new design: the gains of the edited settings (the workflow's design
    // on the model at the device's Ts), not the running ones.
    proto::SetMpc edited = control.acceptedMpc();
    edited.outputWeight[0] = 4.0f;
    edited.outputWeight[1] = 0.5f;
    motorlab::ident::ModelFile atDevice = *m_model;
    atDevice.ts = motorlab::app::controlPeriodS(rig.links->link());
    const auto discrete = atDevice.discrete();
    QVERIFY(discrete.ok());
    motorlab::app::ControllerFile expected;
    QVERIFY(motorlab::app::workflow::designController(discrete.value(), edited, expected).ok());
    QVERIFY(control.designResult().ky == expected.ky);
    QVERIFY(control.designResult().kmpc == expected.kmpc);
    QVERIFY(control.designResult().ky != runningKy);
    QVERIFY(find<QLabel>(control, "gainsLabel")->text() != runningGains);
    QVERIFY(find<QLabel>(control, "gainsLabel")->text().contains(
        QString::number(expected.ky[0], 'g', 4)));
    // Its rig preview stands beside the running design's, and the step plot draws it: the
    // encoder line is the edited design's rig run, the grey one the running design's.
    QVERIFY(!control.previewResult()["device_step"].toObject().isEmpty());
    QVERIFY(control.runningPreview() != nullptr);
    QVERIFY(control.runningPreview()->design.ky == runningKy);
    QVERIFY(control.previewResult()["device_step"].toObject()["overshoot_percent"].toDouble() !=
            control.runningPreview()->step.rig["overshoot_percent"].toDouble());
    {
      auto* plot = find<QCustomPlot>(control, "stepPlot");
      const auto graphNamed = [&](const QString& name) -> QCPGraph* {
        for (int g = 0; g < plot->graphCount(); ++g)
          if (plot->graph(g)->name() == name) return plot->graph(g);
        return nullptr;
      };
      QCPGraph* encoder = graphNamed(QStringLiteral("rig: encoder"));
      QCPGraph* running = graphNamed(QStringLiteral("on the device"));
      QVERIFY(encoder != nullptr && running != nullptr);
      QVERIFY(running->visible());
      QVERIFY(encoder->dataCount() > 0 && running->dataCount() > 0);
      // The encoder line is the edited design's rig run sample for sample (the workflow's
      // preview of the edited settings, computed here on its own), and not the running one.
      motorlab::app::workflow::DesignPreview own;
      QVERIFY(motorlab::app::workflow::previewDesign(discrete.value(), edited,
                                                     control.estimatorSettings(), {}, own)
                  .ok());
      QCOMPARE(encoder->dataCount(), static_cast<int>(own.step.encoder.size()));
      int k = 0, differs = 0;
      for (auto it = encoder->data()->constBegin(); it != encoder->data()->constEnd(); ++it, ++k)
        QCOMPARE(it->value, own.step.encoder[static_cast<std::size_t>(k)]);
      k = 0;
      for (auto it = running->data()->constBegin();
           it != running->data()->constEnd() && k < encoder->dataCount(); ++it, ++k)
        differs += std::abs(it->value - own.step.encoder[static_cast<std::size_t>(k)]) > 1e-3;
      QVERIFY(differs > 0);
    }
    QVERIFY2(control.pendingChange().contains(QStringLiteral("position weight 1 → 4")),
             qPrintable(control.pendingChange()));
    // The status says which design the device runs and what Apply would send.
    const QString running = find<QLabel>(control, "runningLabel")->text();
    QVERIFY2(running.contains(QStringLiteral("The device runs controller #1")) &&
                 running.contains(QStringLiteral("Apply will send SET_MPC: ")) &&
                 running.contains(QStringLiteral("position weight 1 → 4")),
             qPrintable(running));
    QCOMPARE(answered.size(), 0);
    QCOMPARE(device->controller().config().outputWeight[0], 1.0f);  // still the running design
    QCOMPARE(device->controller().config().outputWeight[1], 0.0f);

    // Apply sends exactly the previewed design, as SET_MPC, to the running motor.
    const std::vector<double> previewedKy = control.designResult().ky;
    QVERIFY2(control.applyLive(&error), qPrintable(error));
    QVERIFY(answered.wait(3000));
    QVERIFY2(answered.at(0).at(0).toBool(), qPrintable(answered.at(0).at(1).toString()));
    const std::size_t switchedAt = track.samples().size();
    QCOMPARE(device->mode(), proto::Mode::kClosedLoop);  // retuned, not restarted
    QCOMPARE(device->controller().config().outputWeight[0], 4.0f);
    QCOMPARE(device->controller().config().outputWeight[1], 0.5f);
    QCOMPARE(control.acceptedCount(), 2);
    QCOMPARE(rig.ws->controller().outputWeight[0], 4.0f);
    QVERIFY(control.runningPreview()->design.ky == previewedKy);
    // The gains the device built (CONTROLLER_INFO) are the previewed design's.
    QTRY_VERIFY_WITH_TIMEOUT(!control.deviceCheck().isEmpty(), 2000);
    QVERIFY(control.deviceCheck()["matches"].toBool());
    QVERIFY(control.designResult().ky == previewedKy);

    // Revert: the device and the display go back to the design before.
    QTRY_VERIFY_WITH_TIMEOUT(track.samples().size() > switchedAt + 100, 5000);
    control.revert();
    QCOMPARE(find<QDoubleSpinBox>(control, "positionWeightSpin")->value(), 1.0);
    QVERIFY(control.designResult().ky == runningKy);  // shown at once, before the device answers
    QCOMPARE(find<QLabel>(control, "gainsLabel")->text(), runningGains);
    answered.clear();
    QVERIFY(answered.wait(3000));
    QVERIFY2(answered.at(0).at(0).toBool(), qPrintable(answered.at(0).at(1).toString()));
    QCOMPARE(device->mode(), proto::Mode::kClosedLoop);
    QCOMPARE(device->controller().config().outputWeight[0], 1.0f);
    QCOMPARE(device->controller().config().outputWeight[1], 0.0f);
    QCOMPARE(control.acceptedCount(), 1);
    QCOMPARE(rig.ws->controller(), control.acceptedMpc());
    QVERIFY(control.previewCurrent());
    QVERIFY(control.designResult().ky == runningKy);
    QCOMPARE(find<QLabel>(control, "gainsLabel")->text(), runningGains);

    // Undo puts the reverted edit back on the page, previewed again and not sent.
    answered.clear();
    QVERIFY(control.undo());
    QCOMPARE(find<QDoubleSpinBox>(control, "positionWeightSpin")->value(), 4.0);
    QTRY_VERIFY_WITH_TIMEOUT(control.previewCurrent(), 30000);
    QVERIFY(control.designResult().ky == previewedKy);
    QCOMPARE(answered.size(), 0);
    QCOMPARE(device->controller().config().outputWeight[0], 1.0f);

    track.stop();  // ends the run at once
    QCOMPARE(finished.size(), 1);
    QCOMPARE(finished.at(0).at(0).value<RunOutcome>().status, RunOutcome::Status::kAborted);
    // No duty step beyond the Δu limit anywhere in the run, the two switches included.
    const auto& s = track.samples();
    double largest = 0, atSwitch = 0;
    for (std::size_t k = 1; k < s.size(); ++k) {
      QCOMPARE(s[k].sampleIndex, s[k - 1].sampleIndex + 1);  // no sample lost: every step seen
      const double du = std::abs(s[k].u - s[k - 1].u);
      largest = std::max(largest, du);
      if (k + 50 > switchedAt && k < switchedAt + 10) atSwitch = std::max(atSwitch, du);
    }
    qInfo("largest duty step %.3f %%/sample over %zu samples (%.3f around the retune), limit %.1f",
          largest, s.size(), atSwitch, kDuLimit);
    QVERIFY2(largest <= kDuLimit + 1e-3, qPrintable(QString::number(largest)));
    QVERIFY2(largest >= kDuLimit - 0.05, qPrintable(QString::number(largest)));  // it did bind
    QVERIFY(atSwitch > 0);  // the duty was moving at the switch
  }

  void customCsvReferenceIsStreamedAndFollowed() {
    // A fast 2 m move at 1 s, held to 20 s: longer than the device's 256-sample buffer.
    const QString csv = m_dir.filePath(QStringLiteral("reference.csv"));
    {
      QFile f(csv);
      QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Text));
      QTextStream out(&f);
      out << "# a custom reference\ntime_s,position_m\n0,0\n1,0\n1.2,2\n20,2\n";
    }
    std::vector<float> ref;
    QString error;
    QVERIFY2(TrackPage::readReferenceCsv(csv, 0.02, ref, error), qPrintable(error));
    QCOMPARE(ref.size(), std::size_t{1001});
    QCOMPARE(ref[55], 1.0f);  // 1.1 s: half way up
    QFile bad(m_dir.filePath(QStringLiteral("bad.csv")));
    QVERIFY(bad.open(QIODevice::WriteOnly | QIODevice::Text));
    bad.write("t,x\n0,0\n1,oops\n");
    bad.close();
    QVERIFY(!TrackPage::readReferenceCsv(bad.fileName(), 0.02, ref, error));
    QVERIFY2(error == bad.fileName() + QStringLiteral(": line 3, column 2 ('x'): 'oops' is not a number"),
             qPrintable(error));
    // A binary file picked by mistake is named as one, not quoted byte by byte.
    QFile binary(m_dir.filePath(QStringLiteral("binary.csv")));
    QVERIFY(binary.open(QIODevice::WriteOnly));
    binary.write(QByteArray("\x7f" "ELF\x02\x01\x01\0\0\0,\n\xff\xfe", 15).repeated(200));
    binary.close();
    QVERIFY(!TrackPage::readReferenceCsv(binary.fileName(), 0.02, ref, error));
    QCOMPARE(error, binary.fileName() + QStringLiteral(": not a text file (it holds binary data)"));

    Rig rig;
    QVERIFY(makeRig(rig, "csv", 25.0));
    TrackPage& page = *rig.track;
    page.setReference(TrackPage::Reference::kCsv);
    page.setCsvPath(csv);
    page.setDuration(20.0);
    QSignalSpy finished(&page, &TrackPage::trackingFinished);
    QVERIFY2(page.startTracking(&error), qPrintable(error));
    QVERIFY(finished.wait(20000));
    QCOMPARE(finished.at(0).at(0).value<RunOutcome>().status, RunOutcome::Status::kCompleted);
    const auto& s = page.samples();
    QCOMPARE(s.size(), std::size_t{1000});
    // The device ran the streamed samples: its reference is the CSV's, beyond its buffer too.
    QCOMPARE(s[55].reference, 1.0f);
    QCOMPARE(s[900].reference, 2.0f);
    QCOMPARE(rig.links->simLink()->device()->device().counters().underruns, 0u);
    const double finalError = std::abs(s.back().measuredPosition - 2.0);
    qInfo(
        "streamed reference: final error vs encoder %.4f m, RMS %.4f m, final estimate %.4f "
        "encoder %.4f",
        finalError, page.metrics()["rms_error_m"].toDouble(), s.back().estimatedPosition,
        s.back().measuredPosition);
    QVERIFY2(finalError <= 0.1, qPrintable(QString::number(finalError)));
  }
};

QTEST_MAIN(TestTrackPage)
#include "test_track_page.moc"
