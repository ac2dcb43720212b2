// The Experiment page offscreen on the simulated device, driven through its widgets: a 60 s
// random-PWM experiment lands in the session with the duty core/signal generates for the seed
// (and the preview shows the same samples); invalid settings are refused by field and never
// reach the device; abort keeps the rows; a link cut mid-run (at real time) shows at once, ends
// the run within the link's 1 s timeout and leaves every row received on disk; while the device
// is latched after STOP nothing starts until Clear.
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QSignalSpy>
#include <QSpinBox>
#include <QTemporaryDir>
#include <QTest>

#include "app/link/sim_link.hpp"
#include "core/ident/dataset.hpp"
#include "core/signal/excitation.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/workspace.hpp"
#include "ui_test_util.hpp"

using motorlab::app::RunOutcome;
using motorlab::ui::ExperimentPage;
using motorlab::ui::LinkManager;
using motorlab::ui::ScopeWidget;
using motorlab::ui::Workspace;
namespace proto = motorlab::protocol;
namespace sig = motorlab::signal;
using motorlab::test::find;
using motorlab::test::connectSim;

namespace {
// The random PWM the page's defaults describe, built here from the signal library alone.
std::vector<float> expectedRandomPwm(std::uint32_t seed, float duration) {
  sig::ExcitationSpec<float> s;
  s.kind = sig::ExcitationKind::kRandomPwm;
  s.amplitude = 60.0f;
  s.minAmplitude = 40.0f;
  s.holdMin = 5;
  s.holdMax = 25;
  s.duration = duration;
  s.seed = seed;
  sig::Excitation<float> g;
  std::vector<float> out;
  if (!g.reset(s).ok()) return out;
  while (!g.finished()) out.push_back(g.next());
  return out;
}

}  // namespace

class TestExperimentPage : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;

  bool newSession(Workspace& ws, const char* name) {
    QString error;
    const bool ok = ws.createSession(m_dir.filePath(QString::fromLatin1(name)), name, error);
    if (!ok) qWarning("%s", qPrintable(error));
    return ok;
  }

 private slots:
  void sixtySecondRandomPwmLandsInTheSessionAsPreviewed() {
    LinkManager links;
    Workspace ws;
    QVERIFY(newSession(ws, "full"));
    ExperimentPage page(links, ws);
    auto* run = find<QPushButton>(page, "runButton");
    QVERIFY(run);
    QVERIFY(!run->isEnabled());  // no device yet
    QString error;
    QVERIFY(!page.startExperiment(&error));
    QVERIFY2(error.startsWith(QStringLiteral("No device connected")), qPrintable(error));

    // The defaults: the paper's 60 s random PWM at 40..60 % (see experiment_page.hpp).
    QCOMPARE(find<QComboBox>(page, "kindCombo")->currentText(), QStringLiteral("Random PWM"));
    QCOMPARE(find<QDoubleSpinBox>(page, "durationSpin")->value(), 60.0);
    QCOMPARE(find<QDoubleSpinBox>(page, "amplitudeSpin")->value(), 60.0);
    QCOMPARE(find<QDoubleSpinBox>(page, "minAmplitudeSpin")->value(), 40.0);
    QCOMPARE(find<QSpinBox>(page, "holdMinSpin")->value(), 5);
    QCOMPARE(find<QSpinBox>(page, "holdMaxSpin")->value(), 25);
    find<QSpinBox>(page, "seedSpin")->setValue(7);

    const std::vector<float> expected = expectedRandomPwm(7, 60.0f);
    QCOMPARE(expected.size(), std::size_t{3000});
    QCOMPARE(page.previewSamples().size(), expected.size());
    QVERIFY(page.previewSamples() == expected);

    // 10x: at 20x the device declares the link lost after about 15 ms of wall time without a
    // frame (its 300 ms of device time), which a loaded build machine reaches.
    QVERIFY(connectSim(links, 10.0));
    QVERIFY(run->isEnabled());
    QSignalSpy done(&page, &ExperimentPage::experimentFinished);
    QTest::mouseClick(run, Qt::LeftButton);
    QVERIFY(page.isRunning());
    QVERIFY(find<QPushButton>(page, "abortButton")->isEnabled());
    QVERIFY(done.wait(30000));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QVERIFY2(outcome.status == RunOutcome::Status::kCompleted, qPrintable(outcome.message));
    QCOMPARE(outcome.rows, 3000);
    QCOMPARE(ws.experiments(), QStringList{outcome.path});
    QVERIFY(outcome.path.startsWith(ws.session().root()));
    QVERIFY2(page.statusText().startsWith(QStringLiteral("Done: 3000 rows")),
             qPrintable(page.statusText()));
    QCOMPARE(find<QProgressBar>(page, "runProgress")->value(), 1000);
    QCOMPARE(find<ScopeWidget>(page, "experimentDutyScope")->buffer(0).size(), std::size_t{3000});

    const auto data = motorlab::ident::readCsv(outcome.path.toStdString());
    QVERIFY2(data.ok(), data.ok() ? "" : data.error().message.c_str());
    QCOMPARE(data.value().size(), 3000);
    QCOMPARE(data.value().ts, 0.02);
    QVERIFY(data.value().meta("seed") != nullptr && *data.value().meta("seed") == "7");
    for (int k = 0; k < 3000; ++k)
      QCOMPARE(data.value().u(0, k), static_cast<double>(expected[static_cast<std::size_t>(k)]));
    QVERIFY(data.value().y.row(0).cwiseAbs().maxCoeff() > 0.5);  // the wheel moved
    QTRY_VERIFY_WITH_TIMEOUT(page.motorText().startsWith(QStringLiteral("Motor: stopped")), 2000);
  }

  void invalidSettingsAreRefusedByFieldAndNothingIsSent() {
    LinkManager links;
    Workspace ws;
    QVERIFY(newSession(ws, "invalid"));
    ExperimentPage page(links, ws);
    QVERIFY(connectSim(links, 5.0));
    QSignalSpy acks(links.link(), &motorlab::app::DeviceLink::ackReceived);
    QSignalSpy nacks(links.link(), &motorlab::app::DeviceLink::nackReceived);
    auto* status = find<QLabel>(page, "statusLabel");
    auto* preview = find<QLabel>(page, "previewLabel");

    struct Case {
      const char* what;
      std::function<void()> set;
      const char* field;
    };
    const Case cases[] = {
        {"hold min > hold max",
         [&] {
           find<QSpinBox>(page, "holdMinSpin")->setValue(30);
           find<QSpinBox>(page, "holdMaxSpin")->setValue(20);
         },
         "Hold min:"},
        {"amplitude above the duty cap",
         [&] { find<QDoubleSpinBox>(page, "amplitudeSpin")->setValue(90); }, "Amplitude:"},
        {"offset + amplitude above the cap",
         [&] {
           find<QDoubleSpinBox>(page, "dutyCapSpin")->setValue(100);
           find<QDoubleSpinBox>(page, "amplitudeSpin")->setValue(95);
           find<QDoubleSpinBox>(page, "offsetSpin")->setValue(10);
         },
         "Offset:"},
        {"min amplitude above amplitude",
         [&] { find<QDoubleSpinBox>(page, "minAmplitudeSpin")->setValue(70); }, "Min amplitude:"},
        {"zero amplitude", [&] { find<QDoubleSpinBox>(page, "amplitudeSpin")->setValue(0); },
         "Amplitude:"},
    };
    for (const Case& c : cases) {
      page.setExcitation(proto::StartExcitation{});
      page.setDutyCap(80);
      find<QDoubleSpinBox>(page, "minAmplitudeSpin")->setValue(40);
      QVERIFY2(page.validateSettings(), c.what);
      c.set();
      QString error;
      QVERIFY2(!page.startExperiment(&error), c.what);
      QVERIFY2(error.startsWith(QStringLiteral("Refused: %1").arg(QString::fromLatin1(c.field))),
               qPrintable(QStringLiteral("%1: %2").arg(QString::fromLatin1(c.what), error)));
      QCOMPARE(status->text(), error);  // the operator sees the same message
      QVERIFY2(preview->text().contains(QString::fromLatin1(c.field)), qPrintable(preview->text()));
      QVERIFY(page.previewSamples().empty());
      QVERIFY(!page.isRunning());
      // Run is disabled while the settings are invalid, and says why (tooltip, status tip).
      auto* run = find<QPushButton>(page, "runButton");
      QVERIFY2(!run->isEnabled(), c.what);
      QVERIFY2(motorlab::ui::disabledReason(run).startsWith(QString::fromLatin1(c.field)),
               qPrintable(motorlab::ui::disabledReason(run)));
      QVERIFY2(run->toolTip().contains(QStringLiteral("Unavailable: ") + QString::fromLatin1(c.field)),
               qPrintable(run->toolTip()));
      QVERIFY(run->statusTip().startsWith(QStringLiteral("Unavailable: ")));
    }
    page.setExcitation(proto::StartExcitation{});
    page.setDutyCap(80);
    find<QDoubleSpinBox>(page, "minAmplitudeSpin")->setValue(40);
    QVERIFY(find<QPushButton>(page, "runButton")->isEnabled());  // valid again: enabled
    QVERIFY(motorlab::ui::disabledReason(find<QPushButton>(page, "runButton")).isEmpty());
    // Amplitude > 100 % cannot even be entered: the field holds at most 100.
    proto::StartExcitation big;
    big.amplitude = 120.0f;
    page.setExcitation(big);
    QCOMPARE(find<QDoubleSpinBox>(page, "amplitudeSpin")->value(), 100.0);

    // Nothing reached the device: no START_EXCITATION was ACKed or NACKed, the motor never ran,
    // and no recording was made.
    QTest::qWait(200);
    for (const QList<QVariant>& a : acks)
      QVERIFY(a.at(1).toUInt() != static_cast<unsigned>(proto::MessageType::kStartExcitation));
    QCOMPARE(nacks.size(), 0);
    QCOMPARE(links.simLink()->device()->device().mode(), proto::Mode::kIdle);
    QVERIFY(ws.experiments().isEmpty());
    QVERIFY(QDir(ws.session().root()).entryList({"*.csv"}, QDir::Files).isEmpty());
    QVERIFY(QDir(ws.session().root() + "/experiments").entryList(QDir::Files).isEmpty());
  }

  void abortStopsTheMotorAndKeepsTheRows() {
    LinkManager links;
    Workspace ws;
    QVERIFY(newSession(ws, "abort"));
    ExperimentPage page(links, ws);
    QVERIFY(connectSim(links, 10.0));
    QSignalSpy done(&page, &ExperimentPage::experimentFinished);
    QVERIFY(page.startExperiment());
    auto* duty = find<ScopeWidget>(page, "experimentDutyScope");
    QTRY_VERIFY_WITH_TIMEOUT(duty->buffer(0).size() > 100, 10000);
    QTest::mouseClick(find<QPushButton>(page, "abortButton"), Qt::LeftButton);
    QCOMPARE(done.size(), 1);
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kAborted);
    QVERIFY(outcome.rows > 100 && outcome.rows < 3000);
    QCOMPARE(ws.experiments(), QStringList{outcome.path});
    const auto data = motorlab::ident::readCsv(outcome.path.toStdString());
    QVERIFY(data.ok());
    QCOMPARE(static_cast<qint64>(data.value().size()), outcome.rows);
    QVERIFY2(page.statusText().startsWith(QStringLiteral("Aborted")),
             qPrintable(page.statusText()));
    QTRY_COMPARE_WITH_TIMEOUT(links.simLink()->device()->board().duty(), 0.0f, 2000);
    QTRY_VERIFY_WITH_TIMEOUT(page.motorText().startsWith(QStringLiteral("Motor: stopped")), 2000);
  }

  // After STOP the device is latched: Run says so, a start is refused before anything is sent
  // or a recording is made, and Clear (CLEAR_FAULT) makes it possible again.
  void whileStoppedRunIsRefusedUntilClear() {
    LinkManager links;
    Workspace ws;
    QVERIFY(newSession(ws, "latched"));
    ExperimentPage page(links, ws);
    QVERIFY(connectSim(links, 10.0));
    QVERIFY(links.emergencyStop());
    QTRY_VERIFY_WITH_TIMEOUT(links.link()->deviceLatch() == proto::FaultCode::kEstop, 2000);
    auto* run = find<QPushButton>(page, "runButton");
    QVERIFY(!run->isEnabled());
    const QString why = motorlab::ui::disabledReason(run);
    QVERIFY2(why.startsWith(QStringLiteral("the device is stopped")) &&
                 why.endsWith(QStringLiteral("Clear it first (Ctrl+Shift+R)")),
             qPrintable(why));
    QString error;
    QVERIFY(!page.startExperiment(&error));
    QVERIFY2(error.contains(why), qPrintable(error));
    QVERIFY(ws.experiments().isEmpty());
    QVERIFY(QDir(ws.session().root() + "/experiments").entryList(QDir::Files).isEmpty());

    QVERIFY(links.link()->send(proto::ClearFault{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(run->isEnabled(), 2000);
    QSignalSpy done(&page, &ExperimentPage::experimentFinished);
    QVERIFY2(page.startExperiment(&error), qPrintable(error));
    page.abort();
    QCOMPARE(done.size(), 1);
  }

  // At real time (scale 1) so the times are the operator's.
  void linkLossMidExperimentShowsAtOnceAndKeepsTheRows() {
    LinkManager links;
    Workspace ws;
    QVERIFY(newSession(ws, "loss"));
    ExperimentPage page(links, ws);
    QVERIFY(connectSim(links, 1.0));
    find<QSpinBox>(page, "seedSpin")->setValue(3);
    QSignalSpy done(&page, &ExperimentPage::experimentFinished);
    QVERIFY(page.startExperiment());
    auto* duty = find<ScopeWidget>(page, "experimentDutyScope");
    QTRY_VERIFY_WITH_TIMEOUT(duty->buffer(0).size() >= 40, 5000);  // 0.8 s of the run

    QElapsedTimer clock;
    links.simLink()->setCommLost(true);
    clock.start();
    QTRY_VERIFY_WITH_TIMEOUT(page.statusText().startsWith(QStringLiteral("No telemetry")), 1000);
    const qint64 stallShownMs = clock.elapsed();
    QVERIFY(done.wait(3000));
    const qint64 endedMs = clock.elapsed();
    qInfo("telemetry stall shown after %lld ms, run ended (link lost) after %lld ms", stallShownMs,
          endedMs);
    QVERIFY2(stallShownMs <= 500, qPrintable(QString::number(stallShownMs)));
    // DeviceLink declares the loss after 1 s without a valid frame, checked every 100 ms.
    QVERIFY2(endedMs <= 1300, qPrintable(QString::number(endedMs)));
    const auto outcome = done.at(0).at(0).value<RunOutcome>();
    QCOMPARE(outcome.status, RunOutcome::Status::kFailed);
    QCOMPARE(outcome.message, QStringLiteral("link lost"));
    QVERIFY2(page.statusText().startsWith(QStringLiteral("LINK LOST")),
             qPrintable(page.statusText()));
    QVERIFY2(page.motorText().contains(QStringLiteral("link lost")), qPrintable(page.motorText()));

    // Every row received is on disk, loads back, is the seed's excitation, and is in the session.
    QVERIFY(outcome.rows >= 40);
    QCOMPARE(static_cast<qint64>(duty->buffer(0).size()), outcome.rows);
    QCOMPARE(ws.experiments(), QStringList{outcome.path});
    const auto data = motorlab::ident::readCsv(outcome.path.toStdString());
    QVERIFY2(data.ok(), data.ok() ? "" : data.error().message.c_str());
    QCOMPARE(static_cast<qint64>(data.value().size()), outcome.rows);
    const std::vector<float> expected = expectedRandomPwm(3, 60.0f);
    for (Eigen::Index k = 0; k < data.value().size(); ++k)
      QCOMPARE(data.value().u(0, k), static_cast<double>(expected[static_cast<std::size_t>(k)]));

    // The device stopped the motor on its own; when the link returns the page says so.
    QTRY_COMPARE_WITH_TIMEOUT(links.simLink()->device()->board().duty(), 0.0f, 2000);
    links.simLink()->setCommLost(false);
    QTRY_VERIFY_WITH_TIMEOUT(page.motorText().startsWith(QStringLiteral("Motor: stopped")), 3000);
    QVERIFY2(page.statusText().contains(QStringLiteral("link is back")),
             qPrintable(page.statusText()));
  }
};

QTEST_MAIN(TestExperimentPage)
#include "test_experiment_page.moc"
