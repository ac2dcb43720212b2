// Every estimator from the GUI on the simulated device, in the main window at 1280 x 800: the
// identification experiment recorded run by run with the Experiment page's presets, the
// friction-aware fit and the armature's constants on the Identify page beside the linear fit
// (kept with the accepted model), the Control page's combo listing every estimator and refusing
// one whose fit is missing by name, and the Track page running `current` and `friction` with the
// fields prefilled from the model. Each page is grabbed as a PNG (MOTORLAB_GRAB_DIR, else the
// test's temporary folder) to be looked at.
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QTest>
#include <cmath>

#include "app/files/controller_file.hpp"
#include "app/workflow/estimator_fits.hpp"
#include "core/ident/model_file.hpp"
#include "core/protocol/estimator_names.hpp"
#include "ui/main_window.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/identify_page.hpp"
#include "ui/pages/track_page.hpp"
#include "ui/workflow/workspace.hpp"
#include "ui_test_util.hpp"

using motorlab::app::RunOutcome;
using motorlab::test::find;
using motorlab::ui::ControlPage;
using motorlab::ui::ExperimentPage;
using motorlab::ui::IdentifyPage;
using motorlab::ui::MainWindow;
using motorlab::ui::TrackPage;
namespace proto = motorlab::protocol;

class TestEstimatorFits : public QObject {
  Q_OBJECT

  QTemporaryDir m_dir;

  void grab(MainWindow& w, QWidget* page, const char* name) {
    w.showPage(page);
    QTest::qWait(100);  // the layouts settle
    const QString dir = qEnvironmentVariableIsSet("MOTORLAB_GRAB_DIR")
                            ? qEnvironmentVariable("MOTORLAB_GRAB_DIR")
                            : m_dir.path();
    QVERIFY(w.grab().save(QDir(dir).filePath(QString::fromLatin1(name) + ".png")));
  }

  // Upload the Control page's design with the chosen estimator; false with the reason.
  static bool upload(ControlPage& control, QString& error) {
    if (!control.design(&error)) return false;
    if (!QTest::qWaitFor([&] { return control.previewCurrent(); }, 60000)) {
      error = QStringLiteral("no preview within 60 s");
      return false;
    }
    QSignalSpy answered(&control, &ControlPage::deviceAnswered);
    if (!control.upload(&error)) return false;
    if (!answered.wait(5000) || !answered.at(0).at(0).toBool()) {
      error = QStringLiteral("the device did not accept the upload");
      return false;
    }
    return true;
  }

  // A 2 m step with the Track page's estimator; the final error against the encoder.
  static double step(TrackPage& track, QString& error) {
    track.setAmplitude(2.0);
    track.setDuration(15.0);
    QSignalSpy finished(&track, &TrackPage::trackingFinished);
    if (!track.startTracking(&error)) return NAN;
    if (!finished.wait(30000) ||
        finished.at(0).at(0).value<RunOutcome>().status != RunOutcome::Status::kCompleted) {
      error = QStringLiteral("the run did not complete");
      return NAN;
    }
    return std::abs(track.samples().back().measuredPosition - 2.0);
  }

 private slots:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QVERIFY(m_dir.isValid());
    qputenv("MOTORLAB_SESSION_ROOT", m_dir.filePath(QStringLiteral("sessions")).toUtf8());
  }

  void everyEstimatorRunsFromTheGui() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    QString error;
    QVERIFY2(w.workspace().createSession(m_dir.filePath(QStringLiteral("fits")),
                                         QStringLiteral("fits"), error),
             qPrintable(error));
    QVERIFY(motorlab::test::connectSim(w.links(), 50.0));

    // Experiment: the identification experiment's three runs, each named after its preset.
    ExperimentPage& experiment = *w.experimentPage();
    auto* preset = find<QComboBox>(experiment, "presetCombo");
    QCOMPARE(preset->count(), 4);  // custom and the three runs
    // With the GUI's default safety limits (LinkManager::defaultSafetyLimits: a 10 m position
    // window): the friction map's levels alternate in sign in pairs, so it stays inside (a
    // staircase ran 12.3 m out and faulted).
    QVERIFY(w.links().safetyLimits() == motorlab::ui::LinkManager::defaultSafetyLimits());
    QTRY_VERIFY_WITH_TIMEOUT(w.links().safetyLimitsInForce(), 3000);
    for (const auto& run : motorlab::app::workflow::identificationRuns()) {
      experiment.applyPreset(run.name);
      QCOMPARE(experiment.preset(), run.name);
      QVERIFY(experiment.excitation().kind == run.excitation.kind);
      QSignalSpy recorded(&experiment, &ExperimentPage::experimentFinished);
      QVERIFY2(experiment.startExperiment(&error), qPrintable(error));
      QVERIFY(recorded.wait(30000));
      QVERIFY2(recorded.at(0).at(0).value<RunOutcome>().status == RunOutcome::Status::kCompleted,
               qPrintable(run.name + ": " + experiment.statusText()));
      QVERIFY2(QFileInfo(experiment.lastRecording()).fileName().startsWith(run.name),
               qPrintable(experiment.lastRecording()));
      QTest::qWait(300);  // the wheel at rest
    }
    // A field edited by hand makes it custom again.
    find<QDoubleSpinBox>(experiment, "amplitudeSpin")->setValue(20.0);
    QVERIFY(experiment.preset().isEmpty());
    grab(w, &experiment, "experiment-presets-1280x800");

    // Identify: the staircases are chosen for the friction-aware fit, not as validation data.
    IdentifyPage& identify = *w.identifyPage();
    w.showPage(&identify);
    QVERIFY(find<QCheckBox>(identify, "frictionCheck")->isChecked());
    QVERIFY(find<QComboBox>(identify, "frictionMapCombo")->currentText().startsWith("friction-map"));
    QVERIFY2(find<QComboBox>(identify, "deadBandCombo")->currentText().startsWith("dead-band"),
             qPrintable(find<QComboBox>(identify, "deadBandCombo")->currentText() + " of " +
                        w.workspace().experiments().join(", ")));
    QSignalSpy fitted(&identify, &IdentifyPage::fitFinished);
    QVERIFY2(identify.startFit(&error), qPrintable(error));
    QVERIFY(fitted.wait(180000));
    QVERIFY2(fitted.at(0).at(0).toBool(), qPrintable(identify.statusText()));
    const motorlab::ident::ModelFile* shown = identify.model();
    QVERIFY(shown != nullptr && shown->friction && shown->armature);
    auto* table = find<QTableWidget>(identify, "fitTable");
    bool number = false;
    const double frictionFit = table->item(0, 2)->text().toDouble(&number);
    QVERIFY2(number && frictionFit > 90.0 && frictionFit <= 100.0,
             qPrintable(table->item(0, 2)->text()));
    const QString label = find<QLabel>(identify, "frictionLabel")->text();
    QVERIFY2(label.contains("Friction: ") && label.contains("Armature: R "), qPrintable(label));
    // The default rig's dead band (2 %) and R (0.5 Ω ± 5 %, as the CLI's test bounds it).
    QVERIFY2(std::abs(shown->armature->dead_band - 2.0) <= 0.1, qPrintable(label));
    const QString accepted = identify.acceptModel(&error);
    QVERIFY2(!accepted.isEmpty(), qPrintable(error));
    QVERIFY(w.workspace().model()->friction && w.workspace().model()->armature);
    const auto reread = motorlab::ident::readModelJson(accepted.toStdString());
    QVERIFY(reread.ok() && reread->friction && reread->armature);  // the session keeps them
    grab(w, &identify, "identify-friction-1280x800");

    // Control: every estimator of the table, each with what it needs from the model.
    ControlPage& control = *w.controlPage();
    auto* combo = find<QComboBox>(control, "estimatorCombo");
    QCOMPARE(combo->count(), static_cast<int>(std::size(proto::kEstimatorNames)));
    for (int i = 0; i < combo->count(); ++i)
      QCOMPARE(combo->itemText(i), QString::fromLatin1(proto::kEstimatorNames[i].name));
    combo->setCurrentIndex(combo->findData(static_cast<int>(proto::EstimatorKind::kCurrent)));
    const proto::SetEstimator current = control.estimatorSettings();
    QCOMPARE(current.kind, proto::EstimatorKind::kCurrent);
    QCOMPARE(current.resistance, static_cast<float>(shown->armature->resistance));
    QCOMPARE(current.frictionPositive, static_cast<float>(shown->friction->friction.levelPositive));
    QVERIFY2(upload(control, error), qPrintable(error));
    grab(w, &control, "control-current-1280x800");

    // Track: the Control page's current, its fields prefilled from the model; it runs and lands.
    TrackPage& track = *w.trackPage();
    QCOMPARE(track.estimator(), proto::EstimatorKind::kCurrent);
    QVERIFY(find<QDoubleSpinBox>(track, "trackResistanceSpin")->isEnabled());
    QCOMPARE(find<QDoubleSpinBox>(track, "trackResistanceSpin")->value(),
             std::round(shown->armature->resistance * 1e3) / 1e3);
    double error2m = step(track, error);
    qInfo("current: 2 m step, final error %.4f m", error2m);
    QVERIFY2(std::isfinite(error2m), qPrintable(error));
    QVERIFY2(error2m <= 0.01, qPrintable(QString::number(error2m)));  // issue 14's bound
    grab(w, &track, "track-current-1280x800");
    QTest::qWait(500);
    track.setEstimator(proto::EstimatorKind::kFriction);
    error2m = step(track, error);
    qInfo("friction: 2 m step, final error %.4f m", error2m);
    QVERIFY2(std::isfinite(error2m), qPrintable(error));
    QVERIFY2(error2m <= 0.02, qPrintable(QString::number(error2m)));

    // A model without the fits: the Control page names what is missing.
    motorlab::ident::ModelFile linearOnly = *w.workspace().model();
    linearOnly.friction.reset();
    linearOnly.armature.reset();
    w.workspace().setModel(linearOnly, QString());
    combo->setCurrentIndex(combo->findData(static_cast<int>(proto::EstimatorKind::kFriction)));
    QVERIFY(!control.design(&error));
    QVERIFY2(error.contains("needs the friction-aware fit") && error.contains("Identify page"),
             qPrintable(error));
  }

  // The controller file keeps the estimator it was uploaded with, any of the table.
  void theControllerFileKeepsAnyEstimator() {
    const QDir runs(m_dir.filePath(QStringLiteral("fits/controllers")));
    const QStringList files = runs.entryList({"*.json"}, QDir::Files, QDir::Name);
    QVERIFY(!files.isEmpty());
    motorlab::app::ControllerFile c;
    QString error;
    QVERIFY2(motorlab::app::readControllerFile(runs.filePath(files.last()), c, error),
             qPrintable(error));
    QCOMPARE(c.estimator.kind, proto::EstimatorKind::kCurrent);
  }
};

QTEST_MAIN(TestEstimatorFits)
#include "test_estimator_fits.moc"
