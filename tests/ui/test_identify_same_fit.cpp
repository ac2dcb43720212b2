// The GUI and the CLI run one identification pipeline (issue 12): the Identify page's worker and
// motorlab-cli identify + validate, given the same data and the same settings, report the same
// model and the same fits. Data: EMPS at 50 Hz (tests/data/emps, decimated with the anti-alias
// filter), estimation and validation runs.
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QTest>

#include "core/ident/model_file.hpp"
#include "core/ident/preprocess.hpp"
#include "ui/workflow/identify_worker.hpp"

namespace {

motorlab::ident::Dataset emps(const char* file) {
  namespace ident = motorlab::ident;
  ident::CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {"force_in_N"};
  o.output_columns = {"position_m"};
  auto d = ident::readCsv(std::string(MOTORLAB_EMPS_DIR) + "/" + file, o);
  if (!d.ok()) return {};
  auto dd = ident::decimateDataset(d.value(), 20);
  return dd.ok() ? dd.value() : ident::Dataset{};
}

QJsonObject cli(const QStringList& args, QString& err) {
  QProcess p;
  p.start(QStringLiteral(MOTORLAB_CLI_EXE), QStringList{"--json"} + args);
  if (!p.waitForFinished(60000) || p.exitCode() != 0) {
    err = QString::fromUtf8(p.readAllStandardError());
    return {};
  }
  return QJsonDocument::fromJson(p.readAllStandardOutput()).object();
}

}  // namespace

class TestIdentifySameFit : public QObject {
  Q_OBJECT

 private slots:
  void guiWorkerAndCliReportTheSameFit() {
    QTemporaryDir dir;
    const motorlab::ident::Dataset est = emps("emps_estimation.csv");
    const motorlab::ident::Dataset val = emps("emps_validation.csv");
    QVERIFY(est.size() > 1000 && val.size() > 1000);
    const QString estPath = dir.filePath("est.csv"), valPath = dir.filePath("val.csv");
    QVERIFY(motorlab::ident::writeCsv(est, estPath.toStdString()).code == motorlab::ErrorCode::kOk);
    QVERIFY(motorlab::ident::writeCsv(val, valPath.toStdString()).code == motorlab::ErrorCode::kOk);

    // The same settings on both sides: a fixed order 3 and smoothing at 10 Hz (not the defaults
    // of either, so a setting dropped on one side shows), everything else the workflow's.
    motorlab::ui::IdentifySettings s;
    s.order = 3;
    s.smoothHz = 10.0;
    QString err;
    const QJsonObject id = cli({"identify", "--data", estPath, "--out", dir.filePath("m.json"),
                                "--order", "3", "--smooth", "10"}, err);
    QVERIFY2(!id.isEmpty(), qPrintable(err));
    const QJsonObject va = cli({"validate", "--model", dir.filePath("m.json"), "--data", valPath}, err);
    QVERIFY2(!va.isEmpty(), qPrintable(err));

    motorlab::ui::IdentifyWorker worker;
    QSignalSpy finished(&worker, &motorlab::ui::IdentifyWorker::finished);
    motorlab::ui::IdentifyRequest request;
    // The page hands the worker the recordings as read from their files.
    request.estimation = motorlab::ident::readCsv(estPath.toStdString()).value();
    request.validation = motorlab::ident::readCsv(valPath.toStdString()).value();
    request.settings = s;
    QVERIFY(worker.start(request));
    QVERIFY(finished.wait(60000));
    QVERIFY2(finished.at(0).at(0).toBool(), qPrintable(worker.errorString()));
    const auto& r = worker.result();

    const double cliEst = id["fit_estimation_percent"].toArray()[0].toDouble();
    const double cliVal = va["fit_percent"].toArray()[0].toDouble();
    qInfo("estimation fit: GUI %.6f %%, CLI %.6f %%; validation fit: GUI %.6f %%, CLI %.6f %%",
          r.model.fit_estimation[0], cliEst, r.model.fit_validation[0], cliVal);
    QCOMPARE(id["order"].toInt(), r.model.continuous.nx());
    QVERIFY(std::abs(r.model.fit_estimation[0] - cliEst) < 1e-9);
    QVERIFY(std::abs(r.model.fit_validation[0] - cliVal) < 1e-9);
    const auto file = motorlab::ident::readModelJson(dir.filePath("m.json").toStdString());
    QVERIFY(file.ok());
    QVERIFY((file.value().continuous.A - r.model.continuous.A).norm() <=
            1e-12 * r.model.continuous.A.norm());
  }
};

QTEST_MAIN(TestIdentifySameFit)
#include "test_identify_same_fit.moc"
