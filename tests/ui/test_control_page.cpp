// The Control page offscreen on the simulated device, with a model identified in the test from
// a random-PWM experiment (as the operator would get it from the Identify page): the Table 1
// design gives app::workflow::designController's gains and previews that land; invalid settings
// are refused naming the field and nothing reaches the device; an upload is ACKed and the device
// builds the designed gains; a NACK keeps the previous controller; disabled buttons name their
// reason; tune to spec (kalman) finds weights meeting the issue's spec and Use selected previews
// them unsent; undo restores an edit.
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFile>
#include <QJsonArray>
#include <QLabel>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QSpinBox>
#include <QTableWidget>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>
#include <memory>

#include "app/link/sim_link.hpp"
#include "app/workflow/workflow.hpp"
#include "core/ident/model_file.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/workspace.hpp"
#include "identified_model.hpp"
#include "ui_test_util.hpp"

using motorlab::ui::ControlPage;
using motorlab::ui::LinkManager;
using motorlab::ui::Workspace;
namespace proto = motorlab::protocol;
namespace wf = motorlab::app::workflow;
using motorlab::test::find;
using motorlab::test::connectSim;

namespace {

// design() and the wait for its preview (the worker thread) to be shown.
bool designAndWait(ControlPage& page, QString* error) {
  QSignalSpy ready(&page, &ControlPage::previewReady);
  if (!page.design(error)) return false;
  if (!QTest::qWaitFor([&] { return page.previewCurrent(); }, 30000)) {
    if (error) *error = QStringLiteral("the preview did not arrive within 30 s");
    return false;
  }
  return true;
}

}  // namespace

class TestControlPage : public QObject {
  Q_OBJECT

  QTemporaryDir m_dir;
  std::unique_ptr<motorlab::ident::ModelFile> m_model;

  // A fresh workspace holding the identified model, its session in the test's folder.
  std::unique_ptr<Workspace> workspace(const char* name) {
    auto ws = std::make_unique<Workspace>();
    QString error;
    if (!ws->createSession(m_dir.filePath(QString::fromLatin1(name)), QString::fromLatin1(name),
                           error)) {
      qWarning("%s", qPrintable(error));
    }
    ws->setModel(*m_model, QString());
    return ws;
  }

 private slots:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QVERIFY(m_dir.isValid());
    m_model = std::make_unique<motorlab::ident::ModelFile>();
    QString error;
    QVERIFY2(motorlab::test::identifyRigModel(m_dir.path(), *m_model, error), qPrintable(error));
  }

  void table1DesignGivesTheWorkflowGainsAndPreviewsThatLand() {
    auto ws = workspace("design");
    LinkManager links;
    ControlPage page(links, *ws);
    // The defaults are the paper's Table 1.
    QCOMPARE(find<QSpinBox>(page, "npSpin")->value(), 30);
    QCOMPARE(find<QSpinBox>(page, "ncSpin")->value(), 4);
    QCOMPARE(find<QDoubleSpinBox>(page, "rSpin")->value(), 0.1);
    QCOMPARE(find<QDoubleSpinBox>(page, "positionWeightSpin")->value(), 1.0);
    QCOMPARE(find<QDoubleSpinBox>(page, "speedWeightSpin")->value(), 0.0);
    QVERIFY(find<QLabel>(page, "tsLabel")->text().startsWith(QStringLiteral("0.02 s")));
    QString error;
    QVERIFY2(designAndWait(page, &error), qPrintable(error));

    const auto d = m_model->discrete();
    QVERIFY(d.ok());
    motorlab::app::ControllerFile expected;
    QVERIFY(wf::designController(d.value(), proto::SetMpc{}, expected).ok());
    const motorlab::app::ControllerFile& got = page.designResult();
    QVERIFY(got.ky == expected.ky);
    QVERIFY(got.kmpc == expected.kmpc);
    QCOMPARE(got.kmpc.size(), std::size_t{6});  // [Δx (4); y (2)]
    QVERIFY(find<QLabel>(page, "gainsLabel")->text().contains(QString::number(expected.ky[0], 'g', 4)));

    // Previews: the model tracks itself tightly; the rig (sensorless, nonlinear) lands within
    // the paper's 0.1 m.
    const QJsonObject p = page.previewResult();
    const double modelStep = p["model_step"].toObject()["final_error_m"].toDouble();
    const double rigStep = p["device_step"].toObject()["final_error_m"].toDouble();
    const double rigSine = p["device_sine"].toObject()["rms_error_m"].toDouble();
    qInfo("preview: model step final error %.4f m, rig step %.4f m, rig sine RMS %.4f m", modelStep,
          rigStep, rigSine);
    QVERIFY2(modelStep < 0.01, qPrintable(QString::number(modelStep)));
    QVERIFY2(rigStep <= 0.1, qPrintable(QString::number(rigStep)));
    QVERIFY2(rigSine < 0.5, qPrintable(QString::number(rigSine)));
    QCOMPARE(p["device_step"].toObject()["samples"].toDouble(), 750.0);  // 15 s at 20 ms
    // The model preview scores as the CLI's app::workflow::simulateOnModel does.
    QJsonObject cli;
    QVERIFY(wf::simulateOnModel(d.value(), proto::SetMpc{}, proto::SetReference{}, 15.0, cli,
                                m_model->input_offset)
                .ok());
    for (const char* key :
         {"final_error_m", "overshoot_percent", "rise_time_s", "settling_time_s"}) {
      QCOMPARE(p["model_step"].toObject()[QLatin1String(key)].toDouble(),
               cli[QLatin1String(key)].toDouble());
    }
    // The STM32's solve time of the design, in the table's rig column (a number of µs).
    auto* table = find<QTableWidget>(page, "comparisonTable");
    const QString solve = table->item(table->rowCount() - 1, 1)->text();
    bool isNumber = false;
    QVERIFY2(solve.toDouble(&isNumber) > 0 && isNumber, qPrintable(solve));
  }

  void aDesignThatCannotHoldItsModelIsSaidAndTheFixClearsIt() {
    // GIVEN a motor with a 1 s mechanical time constant: Table 1's Np 30 (0.6 s) cannot hold it
    // on the model itself, and no Np the device takes can (tests/core/golden: from Np 51)
    QFile f(m_dir.filePath(QStringLiteral("slow.json")));
    QVERIFY(f.open(QIODevice::WriteOnly));
    f.write(R"({"format": "motorlab-model", "version": 1, "method": "test: a slow motor",
      "inputs": [{"name": "duty", "unit": "%"}],
      "outputs": [{"name": "position", "unit": "m"}, {"name": "speed", "unit": "m/s"}],
      "continuous": {"A": [[0, 1], [0, -1]], "B": [[0], [0.02]], "C": [[1, 0], [0, 1]],
                     "D": [[0], [0]]}, "Ts_s": 0.02})");
    f.close();
    const auto slow = motorlab::ident::readModelJson(f.fileName().toStdString());
    QVERIFY(slow.ok());
    Workspace ws;
    QString error;
    QVERIFY2(
        ws.createSession(m_dir.filePath(QStringLiteral("slow")), QStringLiteral("slow"), error),
        qPrintable(error));
    ws.setModel(slow.value(), QString());
    LinkManager links;
    ControlPage page(links, ws);
    // WHEN the Table 1 design is previewed
    QVERIFY2(designAndWait(page, &error), qPrintable(error));
    // THEN the page says so in its status and beside the gains, with what would hold it
    auto* status = find<QLabel>(page, "controlStatus");
    QVERIFY2(status->text().startsWith(
                 QStringLiteral("Designed, but it is UNSTABLE on its own model")),
             qPrintable(status->text()));
    QVERIFY2(status->text().contains(QStringLiteral("R 0.001 holds it at Np 30")),
             qPrintable(status->text()));
    QVERIFY(find<QLabel>(page, "gainsLabel")->text().contains(QStringLiteral("Loop: UNSTABLE")));
    QVERIFY(page.previewResult()["loop"].toObject()["largest_pole_modulus"].toDouble() > 1.0);
    // AND WHEN R is set to what it names, the warning goes
    find<QDoubleSpinBox>(page, "rSpin")->setValue(0.001);
    QVERIFY2(designAndWait(page, &error), qPrintable(error));
    QVERIFY2(!status->text().contains(QStringLiteral("UNSTABLE")), qPrintable(status->text()));
    QVERIFY(find<QLabel>(page, "gainsLabel")->text().contains(QStringLiteral("Loop: stable")));
    QVERIFY(page.previewResult()["loop"].toObject()["largest_pole_modulus"].toDouble() < 1.0);
  }

  void invalidSettingsAreRefusedNamingTheFieldAndNothingIsSent() {
    auto ws = workspace("invalid");
    LinkManager links;
    ControlPage page(links, *ws);
    QVERIFY(connectSim(links, 10.0));
    auto* device = links.simLink()->device();
    auto* nc = find<QSpinBox>(page, "ncSpin");
    auto* r = find<QDoubleSpinBox>(page, "rSpin");
    auto* uMin = find<QDoubleSpinBox>(page, "uMinSpin");
    auto* uMax = find<QDoubleSpinBox>(page, "uMaxSpin");
    auto* status = find<QLabel>(page, "controlStatus");
    QString error;

    // The page's check is the device's (protocol::check with the limits from its HELLO_ACK):
    // the field, the rule and the device's range.
    nc->setValue(31);  // Np is 30, the device's Nc maximum 6
    QVERIFY(!page.upload(&error));
    QCOMPARE(error, QStringLiteral("Nc = 31: 1 <= Nc <= min(Np, maxNc), here 1 .. 6"));
    QVERIFY(status->text().contains(error));
    nc->setValue(4);

    r->setValue(-0.1);
    QVERIFY(!page.upload(&error));
    QCOMPARE(error, QStringLiteral("rWeight (R on Δu) = -0.1: R > 0"));
    r->setValue(0.1);

    // Which of the two output weights is wrong, as the page labels them.
    auto* position = find<QDoubleSpinBox>(page, "positionWeightSpin");
    auto* speed = find<QDoubleSpinBox>(page, "speedWeightSpin");
    speed->setValue(-2.0);
    QVERIFY(!page.upload(&error));
    QCOMPARE(error, QStringLiteral("outputWeight (speed weight) = -2: each >= 0, one > 0"));
    // Nor does the page say what Upload would send: it sends nothing.
    QVERIFY2(!page.runningText().contains(QStringLiteral("will send")) &&
                 !page.runningText().contains(QStringLiteral("Upload sends")),
             qPrintable(page.runningText()));
    speed->setValue(0.0);
    position->setValue(-1.0);
    QVERIFY(!page.upload(&error));
    QCOMPARE(error, QStringLiteral("outputWeight (position weight) = -1: each >= 0, one > 0"));
    position->setValue(0.0);
    QVERIFY(!page.upload(&error));
    QCOMPARE(error, QStringLiteral("outputWeight (position and speed weights) = 0: each >= 0, one > 0"));
    position->setValue(1.0);

    uMin->setValue(50);
    uMax->setValue(20);
    QVERIFY(!page.upload(&error));
    QCOMPARE(error, QStringLiteral("uMin (lowest duty) = 50: -100 <= uMin < uMax [%], here -100 .. 20"));
    uMin->setValue(20);
    QVERIFY(!page.upload(&error));  // equal is refused too
    QVERIFY(error.startsWith(QStringLiteral("uMin")));

    // Nothing was sent: the device has no model and no MPC, and the workspace no controller.
    QTest::qWait(200);
    QVERIFY(!device->device().hasModel());
    QVERIFY(!device->device().hasMpc());
    QVERIFY(!page.isBusy());
    QVERIFY(!ws->hasController());
  }

  void uploadIsAckedAndANackKeepsTheOldController() {
    auto ws = workspace("upload");
    LinkManager links;
    ControlPage page(links, *ws);
    QVERIFY(connectSim(links, 10.0));
    auto* device = links.simLink()->device();
    QSignalSpy answered(&page, &ControlPage::deviceAnswered);
    QString error;
    QTRY_VERIFY_WITH_TIMEOUT(page.previewCurrent(), 30000);
    QVERIFY2(page.upload(&error), qPrintable(error));
    QVERIFY(answered.wait(5000));
    QVERIFY2(answered.at(0).at(0).toBool(), qPrintable(answered.at(0).at(1).toString()));
    QVERIFY(device->device().hasModel() && device->device().hasMpc());
    QCOMPARE(device->device().controller().config().np, 30);
    QCOMPARE(device->device().controller().config().inputWeight, 0.1f);
    QVERIFY(ws->hasController());
    QCOMPARE(ws->controller(), proto::SetMpc{});
    QCOMPARE(page.acceptedCount(), 1);
    // The device reported the gains it built (CONTROLLER_INFO) and they are the design's.
    auto* check = find<QLabel>(page, "deviceCheckLabel");
    QTRY_VERIFY_WITH_TIMEOUT(!page.deviceCheck().isEmpty(), 2000);
    qInfo("device gains vs design: largest difference %.3g (relative)",
          page.deviceCheck()["max_relative_difference"].toDouble());
    QVERIFY2(page.deviceCheck()["matches"].toBool(), qPrintable(check->text()));
    QVERIFY(check->text().startsWith(QStringLiteral("Device gains match")));
    // The controller is in the session, and reads back as the Workspace's.
    int controllers = 0;
    for (const auto& e : ws->session().entries())
      controllers += e.kind == QLatin1String("controller");
    QCOMPARE(controllers, 1);

    // Np 55 is within the protocol's and the host's limits but beyond the device's (50, from its
    // HELLO_ACK): the page's check is the device's, so it refuses before sending, naming the
    // field and the device's range, and the Table 1 controller stays on it and in the workspace.
    find<QSpinBox>(page, "npSpin")->setValue(55);
    answered.clear();
    QVERIFY(!page.upload(&error));
    QVERIFY2(error.contains(QStringLiteral("Np = 55")) && error.contains(QStringLiteral("1 .. 50")),
             qPrintable(error));
    QCOMPARE(answered.size(), 0);
    QCOMPARE(device->device().controller().config().np, 30);
    QCOMPARE(ws->controller().np, std::uint8_t{30});
    QCOMPARE(page.acceptedCount(), 1);
    QCOMPARE(page.acceptedMpc().np, std::uint8_t{30});
  }

  void disabledButtonsSayWhy() {
    auto ws = workspace("disabled");
    LinkManager links;
    ControlPage page(links, *ws);
    const auto reason = [&](const char* name) {
      return motorlab::ui::disabledReason(find<QPushButton>(page, name));
    };
    QCOMPARE(reason("uploadButton"), QStringLiteral("no device connected (Connect page)"));
    QCOMPARE(reason("revertButton"), QStringLiteral("no device connected (Connect page)"));
    QCOMPARE(reason("undoButton"), QStringLiteral("no edit to undo"));
    QVERIFY(!reason("applyButton").isEmpty());
    for (const char* name : {"uploadButton", "applyButton", "revertButton", "undoButton"}) {
      auto* b = find<QPushButton>(page, name);
      QVERIFY2(!b->isEnabled(), name);
      QVERIFY2(b->toolTip().contains(QStringLiteral("Unavailable: ") + reason(name)),
               qPrintable(b->toolTip()));
    }
    // An edit enables Undo and gives its own tooltip back.
    find<QDoubleSpinBox>(page, "rSpin")->setValue(0.3);
    QVERIFY(find<QPushButton>(page, "undoButton")->isEnabled());
    QVERIFY(reason("undoButton").isEmpty());
    QVERIFY(!find<QPushButton>(page, "undoButton")->toolTip().contains(QStringLiteral("Unavailable")));
  }

  void tuneToSpecFindsWeightsAndUseSelectedPreviewsThemUnsent() {
    auto ws = workspace("tune");
    LinkManager links;
    ControlPage page(links, *ws);
    QVERIFY(connectSim(links, 10.0));
    auto* device = links.simLink()->device();
    find<QComboBox>(page, "estimatorCombo")
        ->setCurrentIndex(find<QComboBox>(page, "estimatorCombo")
                              ->findData(static_cast<int>(proto::EstimatorKind::kKalman)));
    find<QCheckBox>(page, "controlPreviewCheck")->setChecked(true);
    wf::TuneSpec spec;
    QString error;
    QVERIFY2(wf::TuneSpec::parse(QStringLiteral("overshoot=10,settling=3,rms=0.03"), spec, error),
             qPrintable(error));
    page.setTuneSpec(spec);
    QCOMPARE(page.tuneSpec().text(), spec.text());
    QSignalSpy tuned(&page, &ControlPage::tuneFinished);
    QVERIFY2(page.startTune(&error), qPrintable(error));
    QVERIFY(page.isTuning());
    QVERIFY(!page.startTune(&error));  // one search at a time
    QCOMPARE(error, QStringLiteral("a search is running"));
    QVERIFY(tuned.wait(60000));
    QVERIFY(tuned.first().at(0).toBool());
    const wf::TuneResult* result = page.tuneResult();
    QVERIFY(result != nullptr && !result->candidates.empty());
    qInfo("%s", qPrintable(result->summary));
    // The candidates and the trade-off are shown; the spec is met with the encoder estimator.
    QCOMPARE(find<QTableWidget>(page, "candidateTable")->rowCount(),
             static_cast<int>(result->candidates.size()));
    QVERIFY(result->met);
    QVERIFY(result->best()->rig.has_value());
    QVERIFY(result->best()->rig->overshootPercent <= 10.0);
    QVERIFY(result->best()->rig->settlingS >= 0 && result->best()->rig->settlingS <= 3.0);
    QVERIFY(result->best()->rig->sineRmsM <= 0.03);

    // Use selected: the best weights go into the settings and are previewed; nothing is sent.
    QVERIFY(page.useCandidate(0));
    QCOMPARE(page.mpcSettings().rWeight, result->best()->mpc.rWeight);
    QCOMPARE(page.mpcSettings().outputWeight[1], result->best()->mpc.outputWeight[1]);
    QTRY_VERIFY_WITH_TIMEOUT(page.previewCurrent(), 30000);
    QCOMPARE(page.acceptedCount(), 0);
    QVERIFY(!device->device().hasMpc());
    QVERIFY(page.undo());  // an edit like any other
    QCOMPARE(page.mpcSettings().rWeight, 0.1f);
  }

  void undoPutsTheLastEditBack() {
    auto ws = workspace("undo");
    LinkManager links;
    ControlPage page(links, *ws);
    auto* r = find<QDoubleSpinBox>(page, "rSpin");
    auto* wPos = find<QDoubleSpinBox>(page, "positionWeightSpin");
    r->setValue(0.2);
    r->setValue(0.3);  // the same field again: one undo step
    wPos->setValue(2.0);
    QVERIFY(page.undo());
    QCOMPARE(wPos->value(), 1.0);
    QCOMPARE(r->value(), 0.3);
    QVERIFY(page.undo());
    QCOMPARE(r->value(), 0.1);
    QVERIFY(!page.undo());
  }

  void settingsPersistAcrossPages() {
    auto ws = workspace("settings");
    LinkManager links;
    QSettings settings(m_dir.filePath(QStringLiteral("control.ini")), QSettings::IniFormat);
    {
      ControlPage page(links, *ws);
      find<QSpinBox>(page, "npSpin")->setValue(25);
      find<QDoubleSpinBox>(page, "rSpin")->setValue(0.25);
      find<QDoubleSpinBox>(page, "duMaxSpin")->setValue(12.5);
      auto* estimators = find<QComboBox>(page, "estimatorCombo");  // the table's order
      estimators->setCurrentIndex(estimators->findData(static_cast<int>(proto::EstimatorKind::kKalman)));
      page.saveSettings(settings);
    }
    ControlPage page(links, *ws);
    page.restoreSettings(settings);
    const proto::SetMpc m = page.mpcSettings();
    QCOMPARE(m.np, std::uint8_t{25});
    QCOMPARE(m.rWeight, 0.25f);
    QCOMPARE(m.duMax, 12.5f);
    QCOMPARE(m.duMin, -100.0f);
    QCOMPARE(page.estimatorSettings().kind, proto::EstimatorKind::kKalman);
    QVERIFY(!page.undo());  // restoring is not an edit
  }
};

QTEST_MAIN(TestControlPage)
#include "test_control_page.moc"
