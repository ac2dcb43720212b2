// The Identify page offscreen, on two 60 s random-PWM experiments recorded from the simulated
// device through the Experiment page (estimation seed 1, validation seed 2, the page defaults):
// an order-4 fit in the worker thread validates at >= 95 % position and >= 85 % speed on the
// other run while the GUI thread keeps serving the link; Accept writes a model JSON that
// readModelJson loads; Cancel mid-fit leaves the previous model; a malformed CSV is refused
// naming its line, an empty, binary or garbled one as such, and a refused file leaves what was
// loaded; a file without a '# roles:' line has its columns guessed in red and chosen with
// Columns…; a split, decimated run, the paper preset and the exports work.
#include <qcustomplot.h>
#include <QApplication>
#include <QComboBox>
#include <QDialogButtonBox>
#include <QFile>
#include <QLabel>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSignalSpy>
#include <QSpinBox>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QTest>
#include <QTimer>

#include "app/link/sim_link.hpp"
#include "core/ident/model_file.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/column_roles_dialog.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/identify_page.hpp"
#include "ui/workflow/workspace.hpp"
#include "ui_test_util.hpp"

using motorlab::app::RunOutcome;
using motorlab::test::connectSim;
using motorlab::test::find;
using motorlab::ui::ColumnRolesDialog;
using motorlab::ui::ExperimentPage;
using motorlab::ui::IdentifyPage;
using motorlab::ui::LinkManager;
using motorlab::ui::Workspace;

namespace {
QString readAll(const QString& path) {
  QFile f(path);
  return f.open(QIODevice::ReadOnly) ? QString::fromUtf8(f.readAll()) : QString();
}
}  // namespace

class TestIdentifyPage : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir m_dir;
  QString m_session;
  QString m_estimation, m_validation;

  bool openSession(Workspace& ws) {
    QString error;
    if (ws.openSession(m_session, error)) return true;
    qWarning("%s", qPrintable(error));
    return false;
  }

 private slots:
  // Two experiments with the Experiment page's defaults, as an operator records them.
  void initTestCase() {
    m_session = m_dir.filePath(QStringLiteral("session"));
    LinkManager links;
    Workspace ws;
    QString error;
    QVERIFY2(ws.createSession(m_session, QStringLiteral("identify"), error), qPrintable(error));
    ExperimentPage page(links, ws);
    // 10x: at 20x the device declares the link lost after about 15 ms of wall time without a
    // frame (its 300 ms of device time), which a loaded build machine reaches.
    QVERIFY(connectSim(links, 10.0));
    QSignalSpy done(&page, &ExperimentPage::experimentFinished);
    for (int seed : {1, 2}) {
      find<QSpinBox>(page, "seedSpin")->setValue(seed);
      QVERIFY2(page.startExperiment(&error), qPrintable(error));
      QVERIFY(done.wait(30000));
      const auto outcome = done.takeFirst().at(0).value<RunOutcome>();
      QVERIFY2(outcome.status == RunOutcome::Status::kCompleted, qPrintable(outcome.message));
      QCOMPARE(outcome.rows, 3000);
      (seed == 1 ? m_estimation : m_validation) = outcome.path;
    }
    QCOMPARE(ws.experiments(), (QStringList{m_estimation, m_validation}));
  }

  void orderFourFitValidatesOnTheOtherRunAndIsAccepted() {
    Workspace ws;
    QVERIFY(openSession(ws));
    IdentifyPage page(ws);
    // The session's experiments are offered, the first to fit on and the second to validate.
    QCOMPARE(find<QComboBox>(page, "estimationCombo")->currentData().toString(), m_estimation);
    QCOMPARE(find<QComboBox>(page, "validationCombo")->currentData().toString(), m_validation);
    QCOMPARE(find<QSpinBox>(page, "orderSpin")->value(), 4);
    QVERIFY(page.validationFit().isEmpty());

    // A live link while fitting: the GUI thread must keep serving it.
    LinkManager links;
    QVERIFY(connectSim(links, 5.0));
    int telemetryDuringFit = 0;
    bool lostDuringFit = false;
    connect(links.link(), &motorlab::app::DeviceLink::telemetryReceived, this, [&] {
      if (page.isFitting()) ++telemetryDuringFit;
    });
    connect(links.link(), &motorlab::app::DeviceLink::stateChanged, this,
            [&](motorlab::app::DeviceLink::State s) {
              if (s != motorlab::app::DeviceLink::State::Connected) lostDuringFit = true;
            });

    QSignalSpy progress(&page, &IdentifyPage::fitProgress);
    QSignalSpy finished(&page, &IdentifyPage::fitFinished);
    QTest::mouseClick(find<QPushButton>(page, "fitButton"), Qt::LeftButton);
    QVERIFY(page.isFitting());
    QVERIFY(find<QPushButton>(page, "cancelButton")->isEnabled());
    QVERIFY(!find<QPushButton>(page, "fitButton")->isEnabled());
    QVERIFY(finished.wait(60000));
    QCOMPARE(finished.at(0).at(0).toBool(), true);
    QVERIFY(!page.isFitting());
    QVERIFY(progress.size() >= 3);
    QCOMPARE(progress.last().at(0).toDouble(), 1.0);
    qInfo("telemetry frames handled by the GUI thread during the fit: %d", telemetryDuringFit);
    QVERIFY(telemetryDuringFit > 0);
    QVERIFY(!lostDuringFit);

    const QVector<double> v = page.validationFit();
    const QVector<double> e = page.estimationFit();
    QCOMPARE(v.size(), 2);
    QCOMPARE(e.size(), 2);
    qInfo("fit [%%]: estimation %.2f position, %.2f speed; validation %.2f position, %.2f speed",
          e[0], e[1], v[0], v[1]);
    QVERIFY2(v[0] >= 95.0, qPrintable(QString::number(v[0])));
    QVERIFY2(v[1] >= 85.0, qPrintable(QString::number(v[1])));
    QVERIFY2(page.statusText().startsWith(QStringLiteral("Fitted order 4")),
             qPrintable(page.statusText()));

    // What the page shows agrees with the figures.
    auto* table = find<QTableWidget>(page, "fitTable");
    QCOMPARE(table->item(0, 1)->text(), QString::number(v[0], 'f', 2));
    QCOMPARE(table->item(1, 1)->text(), QString::number(v[1], 'f', 2));
    QCOMPARE(table->item(0, 0)->text(), QString::number(e[0], 'f', 2));
    const QString matrices = find<QPlainTextEdit>(page, "matricesText")->toPlainText();
    QVERIFY(matrices.contains(QStringLiteral("A =")) && matrices.contains(QStringLiteral("D =")));
    QVERIFY(matrices.contains(QStringLiteral("Poles, s-plane")));
    QCOMPARE(find<QCustomPlot>(page, "positionPlot")->graph(1)->dataCount(), 3000);
    QCOMPARE(find<QCustomPlot>(page, "speedResidualPlot")->graph(0)->dataCount(), 3000);
    QCPGraph* sv = find<QCustomPlot>(page, "singularValuePlot")->graph(0);
    QVERIFY(sv->dataCount() >= 8);
    for (int i = 1; i < sv->dataCount(); ++i)
      QVERIFY(sv->data()->at(i)->value <= sv->data()->at(i - 1)->value);
    QVERIFY(page.model() != nullptr);
    QCOMPARE(page.model()->continuous.nx(), 4);
    QCOMPARE(page.model()->ts, 0.02);

    // Not the session's model until accepted.
    QVERIFY(ws.model() == nullptr);
    QTest::mouseClick(find<QPushButton>(page, "acceptButton"), Qt::LeftButton);
    QVERIFY(ws.model() != nullptr);
    const QString path = ws.modelPath();
    QVERIFY2(path.startsWith(m_session + QStringLiteral("/models/")), qPrintable(path));
    const auto loaded = motorlab::ident::readModelJson(path.toStdString());
    QVERIFY2(loaded.ok(), loaded.ok() ? "" : loaded.error().message.c_str());
    QCOMPARE(loaded.value().continuous.nx(), 4);
    QCOMPARE(loaded.value().ts, 0.02);
    QCOMPARE(loaded.value().fit_validation.size(), 2);
    QVERIFY(std::abs(loaded.value().fit_validation[0] - v[0]) < 1e-9);
    QVERIFY((loaded.value().continuous.A - page.model()->continuous.A).norm() < 1e-12);
    bool registered = false;
    for (const auto& entry : ws.session().entries())
      registered = registered || (entry.kind == QLatin1String("model") &&
                                  m_session + QLatin1Char('/') + entry.path == path);
    QVERIFY(registered);

    // Exports.
    QString error;
    const QString octave = m_dir.filePath(QStringLiteral("model.m"));
    const QString header = m_dir.filePath(QStringLiteral("model.h"));
    QVERIFY2(page.exportModel(octave, &error), qPrintable(error));
    QVERIFY2(page.exportModel(header, &error), qPrintable(error));
    QVERIFY(readAll(octave).contains(QStringLiteral("Ac = [")));
    QVERIFY(readAll(header).contains(QStringLiteral("motorlab_model")));
    QVERIFY(!page.exportModel(m_dir.filePath(QStringLiteral("model.txt")), &error));
    QVERIFY2(error.contains(QStringLiteral("'.txt'")), qPrintable(error));
  }

  void cancelDuringAFitLeavesThePreviousModel() {
    Workspace ws;
    QVERIFY(openSession(ws));
    IdentifyPage page(ws);
    QString error;
    QVERIFY2(page.loadPaperModel(&error), qPrintable(error));
    const QString previousPath = ws.modelPath();
    QCOMPARE(ws.model()->continuous.A(0, 0), -1.333);
    const QString matricesBefore = find<QPlainTextEdit>(page, "matricesText")->toPlainText();
    const QVector<double> fitBefore = page.validationFit();
    QCOMPARE(fitBefore.size(), 2);
    qInfo("the paper's model on this rig's validation run: %.1f %% position, %.1f %% speed",
          fitBefore[0], fitBefore[1]);

    // A long fit to cut (order 10, up to 500 iterations), cancelled as soon as the page hears
    // of the first PEM iteration.
    find<QSpinBox>(page, "orderSpin")->setValue(10);
    find<QSpinBox>(page, "iterationsSpin")->setValue(500);
    QSignalSpy progress(&page, &IdentifyPage::fitProgress);
    QSignalSpy finished(&page, &IdentifyPage::fitFinished);
    QElapsedTimer clock;
    QString cancelledAt;
    connect(&page, &IdentifyPage::fitProgress, &page, [&](double, const QString& what) {
      if (!cancelledAt.isEmpty() || !what.startsWith(QStringLiteral("PEM iteration"))) return;
      cancelledAt = what;
      clock.start();
      QTest::mouseClick(find<QPushButton>(page, "cancelButton"), Qt::LeftButton);
    });
    QVERIFY(page.startFit(&error));
    QVERIFY(finished.wait(30000));
    QVERIFY2(!cancelledAt.isEmpty(), "the fit ended before its first PEM iteration was reported");
    qInfo("cancelled at '%s'; the fit stopped %lld ms after Cancel", qPrintable(cancelledAt),
          clock.elapsed());
    QCOMPARE(finished.at(0).at(0).toBool(), false);
    QVERIFY(!page.isFitting());
    QVERIFY2(page.statusText().startsWith(QStringLiteral("Fit cancelled")),
             qPrintable(page.statusText()));
    QVERIFY(progress.last().at(0).toDouble() < 1.0);

    // Everything as it was.
    QCOMPARE(ws.modelPath(), previousPath);
    QCOMPARE(ws.model()->continuous.A(0, 0), -1.333);
    QCOMPARE(page.model()->continuous.A(0, 0), -1.333);
    QCOMPARE(find<QPlainTextEdit>(page, "matricesText")->toPlainText(), matricesBefore);
    QCOMPARE(page.validationFit(), fitBefore);
    QVERIFY(find<QPushButton>(page, "fitButton")->isEnabled());
  }

  // EMPS as the benchmark gives it: four columns and no '# roles:' line. It loads, and the page
  // says in red which columns it took (the reference as the output) and how to say otherwise;
  // the data line names the channels.
  void aFileWhoseColumnsWereGuessedIsSaidInRed() {
    Workspace ws;
    IdentifyPage page(ws);
    QString error;
    QVERIFY2(page.setEstimationData(MOTORLAB_EMPS_DIR "/emps_estimation.csv", &error),
             qPrintable(error));
    QVERIFY2(page.statusText().contains(QStringLiteral(
                 "inputs force_in_N, position_m; output reference_m; 24841 samples at Ts 0.001 s "
                 "(guessed: the file has no '# roles:' line")),
             qPrintable(page.statusText()));
    QVERIFY2(page.statusText().contains(QStringLiteral("choose them with Columns…")),
             qPrintable(page.statusText()));
    const QString data = find<QLabel>(page, "dataLabel")->text();
    QVERIFY2(data.contains(QStringLiteral("force_in_N, position_m → reference_m")),
             qPrintable(data));
  }

  // The guess corrected on the page itself: Columns… opens one role box per column, preset to
  // what was read; the choice reads the file again and is kept for that file. A choice the
  // reader refuses leaves the data as they were.
  void aFileWithoutRolesHasItsColumnsChosen() {
    Workspace ws;
    IdentifyPage page(ws);
    auto* columnsButton = find<QPushButton>(page, "estimationColumnsButton");
    QVERIFY(!columnsButton->isEnabled());  // nothing loaded yet
    QString error;
    QVERIFY2(page.setEstimationData(MOTORLAB_EMPS_DIR "/emps_estimation.csv", &error),
             qPrintable(error));
    QVERIFY(columnsButton->isEnabled());

    bool sawDialog = false;
    QTimer::singleShot(0, &page, [&] {
      auto* dialog = qobject_cast<ColumnRolesDialog*>(QApplication::activeModalWidget());
      if (dialog == nullptr) return;
      sawDialog = true;
      const auto role = [&](int i) {
        return find<QComboBox>(*dialog, qPrintable(QStringLiteral("roleCombo_%1").arg(i)))
            ->currentData()
            .toInt();
      };
      // Preset as read: time_s, force_in_N, position_m, reference_m.
      QCOMPARE(role(0), int(ColumnRolesDialog::kTime));
      QCOMPARE(role(1), int(ColumnRolesDialog::kInput));
      QCOMPARE(role(2), int(ColumnRolesDialog::kInput));
      QCOMPARE(role(3), int(ColumnRolesDialog::kOutput));
      auto* ok = dialog->findChild<QDialogButtonBox*>()->button(QDialogButtonBox::Ok);
      dialog->setRole(0, ColumnRolesDialog::kIgnore);
      QVERIFY(!ok->isEnabled());
      QCOMPARE(find<QLabel>(*dialog, "columnsProblemLabel")->text(),
               QStringLiteral("Choose the time column."));
      dialog->setRole(0, ColumnRolesDialog::kTime);
      dialog->setRole(2, ColumnRolesDialog::kOutput);
      dialog->setRole(3, ColumnRolesDialog::kIgnore);
      QVERIFY(ok->isEnabled());
      ok->click();
    });
    columnsButton->click();
    QVERIFY(sawDialog);
    const auto dataLabel = [&] { return find<QLabel>(page, "dataLabel")->text(); };
    QVERIFY2(dataLabel().contains(QStringLiteral(
                 "emps_estimation.csv: 24841 samples (24.841 s at Ts 0.001 s), force_in_N → "
                 "position_m")),
             qPrintable(dataLabel()));
    QVERIFY2(!page.statusText().contains(QStringLiteral("guessed")), qPrintable(page.statusText()));

    // Chosen again from the list, the file keeps its columns.
    QVERIFY(page.setEstimationData(MOTORLAB_EMPS_DIR "/emps_estimation.csv", &error));
    QVERIFY2(dataLabel().contains(QStringLiteral("force_in_N → position_m")),
             qPrintable(dataLabel()));

    // A column the file does not have: named, the data and the choice as they were.
    QVERIFY(!page.setDataColumns(true, QStringLiteral("time_s"), {QStringLiteral("force")},
                                 {QStringLiteral("position_m")}, &error));
    QVERIFY2(error.contains(QStringLiteral("no input column 'force' (its columns: time_s, "
                                           "force_in_N, position_m, reference_m)")),
             qPrintable(error));
    QVERIFY2(dataLabel().contains(QStringLiteral("force_in_N → position_m")),
             qPrintable(dataLabel()));
    QVERIFY(page.setEstimationData(MOTORLAB_EMPS_DIR "/emps_estimation.csv", &error));
    QVERIFY2(dataLabel().contains(QStringLiteral("force_in_N → position_m")),
             qPrintable(dataLabel()));

    // The validation run has a fifth column; chosen the same way by the page's API.
    QVERIFY(page.setValidationData(MOTORLAB_EMPS_DIR "/emps_validation.csv", &error));
    QVERIFY(page.setDataColumns(false, QStringLiteral("time_s"), {QStringLiteral("force_in_N")},
                                {QStringLiteral("position_m")}, &error));
    QVERIFY2(dataLabel().contains(QStringLiteral("Validation — emps_validation.csv: 24841 samples "
                                                 "(24.841 s at Ts 0.001 s), force_in_N → "
                                                 "position_m")),
             qPrintable(dataLabel()));
  }

  // A rig that measures one output: the fit's line names it by the model's channel, with the
  // validation figure (it said "no validation data" for anything but position and speed).
  void aSingleOutputFitIsSaidByItsChannel() {
    const QString path = m_dir.filePath(QStringLiteral("lag.csv"));
    {
      QFile f(path);
      QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Text));
      QByteArray text = "# Ts: 0.02\n# roles: time, input, output\ntime,volts,temperature\n";
      double y = 0;
      for (int k = 0; k < 1500; ++k) {
        const double u = ((k / 15) * 7919 % 13) / 6.0 - 1.0;  // a level held for 0.3 s
        text += QByteArray::number(0.02 * k) + "," + QByteArray::number(u, 'g', 12) + "," +
                QByteArray::number(y, 'g', 12) + "\n";
        y += 0.02 * (-2.0 * y + 3.0 * u);
      }
      f.write(text);
    }
    Workspace ws;
    IdentifyPage page(ws);
    QString error;
    QVERIFY2(page.setEstimationData(path, &error), qPrintable(error));
    page.setSplitFraction(0.7);
    find<QSpinBox>(page, "orderSpin")->setValue(1);
    QSignalSpy done(&page, &IdentifyPage::fitFinished);
    QVERIFY2(page.startFit(&error), qPrintable(error));
    QVERIFY(done.wait(60000));
    QCOMPARE(done.front().front().toBool(), true);
    const QVector<double> fit = page.validationFit();
    QCOMPARE(fit.size(), 1);
    QVERIFY2(fit[0] > 99.0, qPrintable(QString::number(fit[0])));  // noise-free first order
    QVERIFY2(page.statusText().contains(
                 QStringLiteral("validation fit %1 % temperature").arg(fit[0], 0, 'f', 2)),
             qPrintable(page.statusText()));
    // Its plots: titled by the channel, no empty second pair for a speed it does not have.
    auto* first = find<QCustomPlot>(page, "positionPlot");
    auto* title = qobject_cast<QCPTextElement*>(first->plotLayout()->element(0, 0));
    QVERIFY(title != nullptr);
    QCOMPARE(title->text(), QStringLiteral("temperature: measured vs model"));
    QVERIFY(find<QCustomPlot>(page, "speedPlot")->isHidden());
    QVERIFY(find<QCustomPlot>(page, "speedResidualPlot")->isHidden());
  }

  // The chooser's own rule: one time column, an input and an output, or OK stays disabled and
  // the dialog says what is missing.
  void theColumnChooserSaysWhatIsMissing() {
    ColumnRolesDialog dialog(QStringLiteral("log.csv"),
                             {QStringLiteral("t"), QStringLiteral("u"), QStringLiteral("y")},
                             QString(), {}, {});
    auto* ok = dialog.findChild<QDialogButtonBox*>()->button(QDialogButtonBox::Ok);
    QCOMPARE(dialog.problem(), QStringLiteral("Choose the time column."));
    QVERIFY(!ok->isEnabled());
    QVERIFY(dialog.timeColumn().isEmpty());
    dialog.setRole(0, ColumnRolesDialog::kTime);
    dialog.setRole(1, ColumnRolesDialog::kTime);
    QCOMPARE(dialog.problem(), QStringLiteral("One time column only (2 are chosen)."));
    dialog.setRole(1, ColumnRolesDialog::kInput);
    QCOMPARE(dialog.problem(), QStringLiteral("Choose at least one output."));
    dialog.setRole(2, ColumnRolesDialog::kOutput);
    QVERIFY(dialog.problem().isEmpty());
    QVERIFY(ok->isEnabled());
    QCOMPARE(dialog.timeColumn(), QStringLiteral("t"));
    QCOMPARE(dialog.inputColumns(), QStringList{QStringLiteral("u")});
    QCOMPARE(dialog.outputColumns(), QStringList{QStringLiteral("y")});

    // A logger's 60 columns: the list scrolls, the dialog fits a 1280 x 800 screen.
    QStringList many;
    for (int i = 0; i < 60; ++i) many << QStringLiteral("channel_%1").arg(i);
    ColumnRolesDialog wide(QStringLiteral("logger.csv"), many, many[0], {many[1]}, {many[2]});
    QVERIFY(wide.problem().isEmpty());
    QVERIFY2(wide.sizeHint().height() < 700, qPrintable(QString::number(wide.sizeHint().height())));
  }

  void malformedCsvIsRefusedNamingTheLine() {
    const QString bad = m_dir.filePath(QStringLiteral("bad.csv"));
    {
      QFile f(bad);
      QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Text));
      f.write(
          "# Ts: 0.02\n"
          "time,duty,position,speed\n"
          "0,10,0,0\n"
          "0.02,10,0.001,0.05\n"
          "0.04,ten,0.002,0.05\n"
          "0.06,10,0.003,0.05\n");
    }
    Workspace ws;  // no session: a file chosen by hand
    IdentifyPage page(ws);
    QString error;
    QVERIFY(!page.setEstimationData(bad, &error));
    QVERIFY2(error.contains(QStringLiteral("line 5")), qPrintable(error));
    QVERIFY2(error.contains(bad), qPrintable(error));
    QCOMPARE(page.statusText(), error);
    QVERIFY(!find<QPushButton>(page, "fitButton")->isEnabled());
    QVERIFY(!page.startFit(&error));
    QCOMPARE(error, QStringLiteral("Choose the estimation data first."));
    QVERIFY(!page.setValidationData(bad, &error));
    QVERIFY2(error.startsWith(QStringLiteral("Validation data refused")), qPrintable(error));
    QVERIFY(!page.loadModel(m_dir.filePath(QStringLiteral("missing.json")), &error));
    QVERIFY2(error.contains(QStringLiteral("missing.json")), qPrintable(error));
  }

  // Files an operator picks by mistake: each refusal names the file and what is wrong with it
  // in a few readable words (never the file's raw bytes, which widened the page past the
  // window), and the data and model already loaded stay loaded.
  void emptyBinaryAndGarbledFilesAreNamedAndTheLoadedDataStays() {
    const auto write = [&](const char* name, const QByteArray& bytes) {
      const QString path = m_dir.filePath(QString::fromLatin1(name));
      QFile f(path);
      if (!f.open(QIODevice::WriteOnly) || f.write(bytes) != bytes.size())
        qWarning("cannot write %s", name);
      return path;
    };
    QByteArray binary(
        "\x7f"
        "ELF\x02\x01\x01",
        7);
    binary.append(QByteArray(9, '\0'));
    for (int i = 0; i < 3000; ++i) binary.append(static_cast<char>((i * 37) % 256));
    // A text file whose duty cell is 3000 characters with no comma.
    const QByteArray garbled =
        "# Ts: 0.02\ntime,duty,position,speed\n0," + QByteArray(3000, 'x') + ",0,0\n";
    const QString emptyCsv = write("empty.csv", {});
    const QString binaryCsv = write("binary.csv", binary);
    const QString garbledCsv = write("garbled.csv", garbled);
    const QString emptyJson = write("empty.json", {});
    const QString binaryJson = write("binary.json", binary);

    Workspace ws;
    QVERIFY(openSession(ws));
    IdentifyPage page(ws);
    page.resize(1200, 700);
    QVERIFY(page.setEstimationData(m_estimation));
    QVERIFY(page.loadPaperModel());
    const int widthBefore = page.minimumSizeHint().width();
    auto* combo = find<QComboBox>(page, "estimationCombo");

    const struct {
      QString path;
      bool model;
      QString says;
    } cases[] = {
        {emptyCsv, false, emptyCsv + QStringLiteral(": the file is empty")},
        {binaryCsv, false, binaryCsv + QStringLiteral(": not a text file (it holds binary data)")},
        {garbledCsv, false,
         garbledCsv + QStringLiteral(": line 3, column 2 ('duty'): '") +
             QString(40, QLatin1Char('x')) + QStringLiteral("…' is not a number")},
        {emptyJson, true, emptyJson + QStringLiteral(": the file is empty")},
        {binaryJson, true, binaryJson + QStringLiteral(": not a text file (it holds binary data)")},
    };
    for (const auto& c : cases) {
      QString error;
      QVERIFY(!(c.model ? page.loadModel(c.path, &error) : page.setEstimationData(c.path, &error)));
      QVERIFY2(error.endsWith(c.says), qPrintable(error));
      QCOMPARE(error.count(c.path), 1);  // the path once
      QCOMPARE(page.statusText(), error);
      QVERIFY2(page.minimumSizeHint().width() <= widthBefore,
               qPrintable(QStringLiteral("%1 px wide after %2, %3 before")
                              .arg(page.minimumSizeHint().width())
                              .arg(c.path)
                              .arg(widthBefore)));
      // What was loaded before is still what is loaded.
      QCOMPARE(combo->currentData().toString(), m_estimation);
      QVERIFY(find<QPushButton>(page, "fitButton")->isEnabled());
      QVERIFY(page.model() != nullptr);
      QCOMPARE(page.model()->continuous.nx(), 4);
    }
  }

  void oneRunSplitAndDecimatedFitsAndValidatesOnItsTail() {
    Workspace ws;
    QVERIFY(openSession(ws));
    IdentifyPage page(ws);
    QVERIFY(page.setEstimationData(m_estimation));
    page.setSplitFraction(0.7);
    // Fitted at 25 Hz without the input's mean; kept and judged at the recorded 50 Hz.
    find<QSpinBox>(page, "decimateSpin")->setValue(2);
    auto* offsets = find<QComboBox>(page, "offsetCombo");
    offsets->setCurrentIndex(offsets->findText(QStringLiteral("remove the input mean")));
    QVERIFY(!find<QComboBox>(page, "validationCombo")->isEnabled());
    QSignalSpy finished(&page, &IdentifyPage::fitFinished);
    QString error;
    QVERIFY2(page.startFit(&error), qPrintable(error));
    QVERIFY(finished.wait(60000));
    QCOMPARE(finished.at(0).at(0).toBool(), true);
    QCOMPARE(page.model()->ts, 0.02);
    QVERIFY(
        QString::fromStdString(page.model()->method).contains(QStringLiteral("decimated by 2")));
    // Validated on the last 30 % of the run only.
    QCOMPARE(find<QCustomPlot>(page, "positionPlot")->graph(0)->dataCount(), 900);
    const QVector<double> v = page.validationFit();
    QCOMPARE(v.size(), 2);
    qInfo("split 70/30 of one run, decimated by 2: validation fit %.2f %% position, %.2f %% speed",
          v[0], v[1]);
    QVERIFY2(v[0] >= 95.0 && v[1] >= 85.0, qPrintable(QStringLiteral("%1 %2").arg(v[0]).arg(v[1])));
  }
};

QTEST_MAIN(TestIdentifyPage)
#include "test_identify_page.moc"
