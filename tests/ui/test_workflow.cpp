// The operator's whole day in the real main window, offscreen, on the simulated device at 50x
// real time, driven through the pages: connect; two 60 s random-PWM experiments (estimation
// and validation); an order-4 fit in the Identify page's worker thread that validates at
// >= 95 % position and >= 85 % speed; the Table 1 MPC designed and uploaded, with the device's
// reported gains matching the design; a 2 m step whose encoder ends within 0.1 m of it; every
// file in the session folder loads back; the session's log.txt holds every step in order and
// names every file; a second window reopening the session shows the model, the design and the
// last run on their pages. Then E-STOP from each of the seven pages stops
// a turning motor.
#include <QDir>
#include <QFileInfo>
#include <QJsonDocument>
#include <QJsonObject>
#include <QLabel>
#include <QSettings>
#include <QSignalSpy>
#include <QSpinBox>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include "app/link/sim_link.hpp"
#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"
#include "core/model/paper_model.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/main_window.hpp"
#include "ui_test_util.hpp"
#include "ui/pages/connect_page.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/identify_page.hpp"
#include "ui/pages/track_page.hpp"
#include "ui/workflow/workspace.hpp"

using motorlab::app::RunOutcome;
using motorlab::ui::MainWindow;
using motorlab::test::find;
namespace proto = motorlab::protocol;

namespace {
constexpr double kSpeed = 50.0;  // simulated device time per wall-clock time

bool waitForHello(MainWindow& w) {
  return QTest::qWaitFor([&] { return w.links().link() && w.links().link()->hasDeviceInfo(); }, 5000);
}

// Runs one experiment from the Experiment page and returns its recording.
QString runExperiment(MainWindow& w, std::uint32_t seed) {
  auto* page = w.experimentPage();
  proto::StartExcitation ex = page->excitation();  // the page's defaults (random PWM, 60 s)
  ex.seed = seed;
  page->setExcitation(ex);
  QSignalSpy done(page, &motorlab::ui::ExperimentPage::experimentFinished);
  QString error;
  if (!page->startExperiment(&error)) {
    qWarning("experiment refused: %s", qPrintable(error));
    return {};
  }
  if (!done.wait(60000)) return {};
  const auto outcome = done.takeFirst().at(0).value<RunOutcome>();
  if (outcome.status != RunOutcome::Status::kCompleted) {
    qWarning("experiment ended: %s", qPrintable(outcome.message));
    return {};
  }
  return outcome.path;
}
}  // namespace

class TestWorkflow : public QObject {
  Q_OBJECT

  QTemporaryDir sessions_;

 private slots:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QSettings().clear();
    QVERIFY(sessions_.isValid());
    qputenv("MOTORLAB_SESSION_ROOT", sessions_.path().toUtf8());
  }

  void connectExperimentFitDesignTrackAndEverythingIsSaved() {
    MainWindow w;
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    const QString folder = QDir(sessions_.path()).filePath(QStringLiteral("day"));
    QVERIFY(w.newSession(folder));
    QCOMPARE(w.workspace().session().root(), QDir(folder).absolutePath());

    // Connect.
    w.showPage(0);
    QVERIFY(w.connectPage()->selectChoice(QStringLiteral("sim")));
    QVERIFY(w.links().connectSimulated(kSpeed));
    QVERIFY(waitForHello(w));

    // Two 60 s random-PWM experiments (the paper's excitation).
    w.showPage(2);
    QCOMPARE(w.experimentPage()->excitation().kind, proto::ExcitationKind::kRandomPwm);
    QCOMPARE(w.experimentPage()->excitation().duration, 60.0f);
    const QString estimation = runExperiment(w, 11);
    QVERIFY(!estimation.isEmpty());
    const QString validation = runExperiment(w, 12);
    QVERIFY(!validation.isEmpty());
    QCOMPARE(w.workspace().experiments(), (QStringList{estimation, validation}));

    // Fit order 4 in the worker thread; validation on the second run.
    w.showPage(3);
    auto* identify = w.identifyPage();
    QVERIFY(identify->setEstimationData(estimation));
    QVERIFY(identify->setValidationData(validation));
    auto* order = identify->findChild<QSpinBox*>(QStringLiteral("orderSpin"));
    QVERIFY(order);
    QCOMPARE(order->value(), 4);  // the default
    QSignalSpy fitted(identify, &motorlab::ui::IdentifyPage::fitFinished);
    QVERIFY(identify->startFit());
    QVERIFY(fitted.wait(120000));
    QVERIFY(fitted.takeFirst().at(0).toBool());
    const QVector<double> fit = identify->validationFit();
    QCOMPARE(fit.size(), 2);
    qInfo("validation fit: position %.2f %%, speed %.2f %%", fit[0], fit[1]);
    QVERIFY2(fit[0] >= 95.0, qPrintable(QString::number(fit[0])));
    QVERIFY2(fit[1] >= 85.0, qPrintable(QString::number(fit[1])));
    QVERIFY(!identify->acceptModel().isEmpty());
    QVERIFY(w.workspace().model() != nullptr);
    QCOMPARE(w.workspace().model()->continuous.nx(), 4);

    // Design with Table 1 and upload; the device's gains match the design.
    w.showPage(4);
    auto* control = w.controlPage();
    const proto::SetMpc table1 = control->mpcSettings();
    QCOMPARE(table1.np, 30);
    QCOMPARE(table1.nc, 4);
    QCOMPARE(table1.rWeight, 0.1f);
    QString error;
    QVERIFY2(control->design(&error), qPrintable(error));
    QTRY_VERIFY_WITH_TIMEOUT(control->previewCurrent(), 30000);  // Upload sends the preview's
    QSignalSpy answered(control, &motorlab::ui::ControlPage::deviceAnswered);
    QVERIFY2(control->upload(&error), qPrintable(error));
    QVERIFY(answered.wait(10000));
    QVERIFY2(answered.first().at(0).toBool(), qPrintable(answered.first().at(1).toString()));
    QVERIFY(QTest::qWaitFor([&] { return !control->deviceCheck().isEmpty(); }, 5000));
    QVERIFY(control->deviceCheck().value("matches").toBool());
    QVERIFY(w.workspace().hasController());

    // Track a 2 m step.
    w.showPage(5);
    auto* track = w.trackPage();
    track->setReference(motorlab::ui::TrackPage::Reference::kStep);
    track->setAmplitude(2.0);
    track->setDuration(10.0);
    QSignalSpy tracked(track, &motorlab::ui::TrackPage::trackingFinished);
    QVERIFY2(track->startTracking(&error), qPrintable(error));
    QVERIFY(tracked.wait(60000));
    QCOMPARE(tracked.first().at(0).value<RunOutcome>().status, RunOutcome::Status::kCompleted);
    const double finalError = track->metrics().value("final_error_m").toDouble(1e9);
    qInfo("step: final error %.4f m, overshoot %.1f %%", finalError,
          track->metrics().value("overshoot_percent").toDouble());
    QVERIFY2(std::abs(finalError) <= 0.10, qPrintable(QString::number(finalError)));

    // The session folder: manifest entries for each file, each file loads back.
    QString saveError;
    QVERIFY(w.saveSession());
    motorlab::app::Session reopened;
    QVERIFY2(reopened.open(folder, saveError), qPrintable(saveError));
    QStringList kinds;
    for (const auto& e : reopened.entries()) {
      kinds << e.kind;
      const QString path = QDir(folder).filePath(e.path);
      QVERIFY2(QFileInfo::exists(path), qPrintable(path));
      if (e.kind == QLatin1String("experiment") || e.kind == QLatin1String("run")) {
        const auto data = motorlab::ident::readCsv(path.toStdString());
        QVERIFY2(data.ok(), qPrintable(path));
        QVERIFY(data.value().u.size() >= 400);
      } else if (e.kind == QLatin1String("model")) {
        QVERIFY(motorlab::ident::readModelJson(path.toStdString()).ok());
      } else if (e.kind == QLatin1String("controller")) {
        QFile f(path);
        QVERIFY(f.open(QIODevice::ReadOnly));
        QCOMPARE(QJsonDocument::fromJson(f.readAll()).object().value("Np").toInt(), 30);
      }
    }
    QCOMPARE(kinds.count(QStringLiteral("experiment")), 2);
    QVERIFY(kinds.count(QStringLiteral("model")) >= 1);
    QVERIFY(kinds.count(QStringLiteral("controller")) >= 1);
    QCOMPARE(kinds.count(QStringLiteral("run")), 1);
    // The session's log.txt tells the story: every step in order, with each file it wrote.
    QFile logFile(QDir(folder).filePath(QStringLiteral("log.txt")));
    QVERIFY(logFile.open(QIODevice::ReadOnly | QIODevice::Text));
    const QString log = QString::fromUtf8(logFile.readAll());
    qsizetype at = 0;
    for (const char* step :
         {"Connected to", "Experiment started", "Experiment: ", "Experiment started",
          "Experiment: ", "Identify: fitting", "Identify: fitted order",
          "Identify: accepted the model", "Control: uploaded", "Track: started", "Track: ",
          "Saved the session"}) {
      const qsizetype found = log.indexOf(QLatin1String(step), at);
      QVERIFY2(found >= 0, qPrintable(QStringLiteral("'%1' not in the log after offset %2:\n%3")
                                          .arg(QLatin1String(step))
                                          .arg(at)
                                          .arg(log)));
      at = found + 1;
    }
    for (const auto& e : reopened.entries())
      QVERIFY2(log.contains(e.path), qPrintable(e.path + QStringLiteral(" is not named in the log")));

    // A second window opening the session finds the model and the controller again, and each
    // page shows them: Identify the model in use, Control the design (previewed), Track the
    // last run and its metrics.
    MainWindow second;
    QVERIFY(second.openSession(folder));
    QVERIFY(second.workspace().model() != nullptr);
    QVERIFY(second.workspace().hasController());
    QVERIFY2(find<QLabel>(second, "fitStatus")->text().contains(QStringLiteral("in use")),
             qPrintable(find<QLabel>(second, "fitStatus")->text()));
    QCOMPARE(second.controlPage()->mpcSettings(), w.workspace().controller());
    QTRY_VERIFY_WITH_TIMEOUT(second.controlPage()->previewCurrent(), 30000);
    QVERIFY(second.controlPage()->designResult().ky == control->designResult().ky);
    QVERIFY(!find<QLabel>(second, "gainsLabel")->text().startsWith(QStringLiteral("No design")));
    QVERIFY2(find<QLabel>(second, "trackStatus")->text().contains(QStringLiteral("last run")),
             qPrintable(find<QLabel>(second, "trackStatus")->text()));
    QVERIFY(!find<QLabel>(second, "metricsLabel")->text().isEmpty());
  }

  // A model in use before any session exists (loaded from a file) survives the session that
  // Save (or the first recording) creates for it, and lands in it.
  void aModelInUseSurvivesTheSessionMadeForIt() {
    MainWindow w;
    QVERIFY(!w.workspace().hasSession());
    motorlab::ident::ModelFile m;
    m.continuous = motorlab::model::paperModel<motorlab::model::StateSpaceXd>();
    m.ts = 0.02;
    m.inputs = {{"duty", "%"}};
    m.outputs = {{"position", "m"}, {"speed", "m/s"}};
    m.method = "the paper's Eq. 1";
    w.workspace().setModel(m, QString());
    QVERIFY(w.saveSession());
    QVERIFY(w.workspace().hasSession());
    QVERIFY(w.workspace().model() != nullptr);
    const QString path = w.workspace().modelPath();
    QVERIFY2(path.startsWith(w.workspace().session().root()), qPrintable(path));
    const auto back = motorlab::ident::readModelJson(path.toStdString());
    QVERIFY(back.ok());
    QVERIFY(back.value().continuous.A.isApprox(m.continuous.A));
  }

  void estopFromEveryPageStopsTheMotor() {
    MainWindow w;
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    QVERIFY(w.links().connectSimulated(10.0));
    QVERIFY(waitForHello(w));
    auto* sim = w.links().simLink()->device();
    for (int page = 0; page < w.pageNames().size(); ++page) {
      w.showPage(page);
      w.links().link()->send(proto::SetMode{proto::Mode::kOpenLoop, 40.0f});
      QVERIFY(QTest::qWaitFor([&] { return sim->board().duty() == 40.0f; }, 3000));
      QTest::keyClick(&w, Qt::Key_Escape);
      QVERIFY2(QTest::qWaitFor(
                   [&] {
                     return sim->device().mode() == proto::Mode::kIdle && sim->board().duty() == 0.0f;
                   },
                   2000),
               qPrintable(w.pageNames().at(page)));
      // Latched until cleared, once the wheel is at rest.
      QCOMPARE(sim->device().latch(), proto::FaultCode::kEstop);
      QVERIFY(QTest::qWaitFor(
          [&] {
            if (sim->device().latch() == proto::FaultCode::kNone) return true;
            w.clearFault();
            return false;
          },
          5000));
    }
  }
};

QTEST_MAIN(TestWorkflow)
#include "test_workflow.moc"
