// motorlab-cli identify and validate with their defaults on real data (EMPS at 1 kHz and at
// 50 Hz), and every way they refuse or warn about data, each with its exit code and message.
#include <QDir>
#include <QFile>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTemporaryDir>
#include <QTest>
#include <cmath>

#include "tests/app/run_program.hpp"
#include "tests/firmware/rig_model.hpp"

#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"
#include "core/ident/preprocess.hpp"

namespace {

using motorlab::test::cli;
using motorlab::test::Run;

// An EMPS run with the force as input and the position as output (the file has more columns),
// at its 1 kHz or decimated by q with the anti-alias filter (scipy's decimate, as BENCHMARKS.md).
bool empsCsv(const char* file, int q, const QString& out) {
  namespace ident = motorlab::ident;
  ident::CsvOptions o;
  o.time_column = "time_s";
  o.input_columns = {"force_in_N"};
  o.output_columns = {"position_m"};
  auto d = ident::readCsv(std::string(MOTORLAB_EMPS_DIR) + "/" + file, o);
  if (!d.ok()) return false;
  ident::Dataset data = d.value();
  if (q > 1) {
    auto dd = ident::decimateDataset(data, q);
    if (!dd.ok()) return false;
    data = dd.value();
  }
  return ident::writeCsv(data, out.toStdString()).code == motorlab::ErrorCode::kOk;
}

void writeText(const QString& path, const QByteArray& text) {
  QFile f(path);
  QVERIFY(f.open(QIODevice::WriteOnly | QIODevice::Truncate));
  f.write(text);
}

// A random-PWM-like input through a first-order lag, N rows at 50 Hz (for the bad-input cases).
QByteArray lagData(int n, bool constantInput, double holdSeconds = 0.3) {
  QByteArray s = "# Ts: 0.02\n# roles: time, input, output\ntime,u,y\n";
  double y = 0;
  for (int k = 0; k < n; ++k) {
    const double t = 0.02 * k;
    const int level = static_cast<int>(t / holdSeconds);
    const double u = constantInput ? 1.0 : ((level * 7919) % 13) / 6.0 - 1.0;
    s += QByteArray::number(t, 'g', 10) + "," + QByteArray::number(u, 'g', 10) + "," +
         QByteArray::number(y, 'g', 10) + "\n";
    y += 0.02 * (-2.0 * y + 3.0 * u);
  }
  return s;
}

// lagData as a logger on a PC writes it: semicolons, time in ms, stamps off the 20 ms grid by
// up to +-0.5 ms (a deterministic pattern: the seed picks its phase).
QByteArray loggedLagData(int n, int seed) {
  const QList<QByteArray> lines = lagData(n, false).split('\n');
  QByteArray s = "t_ms;u;y\n";
  for (int k = 0; k < n; ++k) {
    const QList<QByteArray> cells = lines[3 + k].split(',');
    const double jitterMs = 0.5 * std::sin(0.7 * (k + seed) * (k % 7 + 1));
    s += QByteArray::number(20.0 * k + jitterMs, 'f', 3) + ";" + cells[1] + ";" + cells[2] + "\n";
  }
  return s;
}

}  // namespace

class TestCliIdentify : public QObject {
  Q_OBJECT

  static constexpr const char* kEmpsEstimation = MOTORLAB_EMPS_DIR "/emps_estimation.csv";
  static constexpr const char* kEmpsValidation = MOTORLAB_EMPS_DIR "/emps_validation.csv";

  QTemporaryDir dir_;
  Run emps_as_recorded_;
  QString path(const QString& name) const { return dir_.filePath(name); }

  // EMPS's 1 kHz estimation run as the benchmark ships it, its columns named, identified once:
  // both EMPS tests read this fit (it is the slowest step of the suite under ASan).
  const Run& empsIdentifiedAsRecorded() {
    if (emps_as_recorded_.code < 0)
      emps_as_recorded_ =
          cli({"--json", "identify", "--data", QString(kEmpsEstimation), "--out",
               path("named.json"), "--input", "force_in_N", "--output", "position_m"});
    return emps_as_recorded_;
  }

  // The validation fit of the 1 kHz model (q 1: the file as recorded) or of the model
  // identified on both runs decimated by q, with the defaults; -1e9 when a step failed.
  double empsFit(int q, int& order) {
    Run r;
    QString model, validation = QString(kEmpsValidation);
    if (q == 1) {
      r = empsIdentifiedAsRecorded();
      model = path("named.json");
    } else {
      const QString tag = QString::number(q);
      model = path("emps" + tag + ".json");
      validation = path("emps_val" + tag + ".csv");
      if (!empsCsv("emps_estimation.csv", q, path("emps_est" + tag + ".csv")) ||
          !empsCsv("emps_validation.csv", q, validation))
        return -1e9;
      r = cli({"--json", "identify", "--data", path("emps_est" + tag + ".csv"), "--out", model});
    }
    if (r.code != 0) {
      qWarning("%s", qPrintable(r.err));
      return -1e9;
    }
    order = QJsonDocument::fromJson(r.out.toUtf8()).object()["order"].toInt();
    r = cli({"--json", "validate", "--model", model, "--data", validation, "--strict"});
    if (r.code != 0) {
      qWarning("%s", qPrintable(r.err));
      return -1e9;
    }
    return QJsonDocument::fromJson(r.out.toUtf8()).object()["fit_percent"].toArray()[0].toDouble();
  }

 private slots:
  // BENCHMARKS.md's figures before issue 13 (order 2, force offset removed by hand, the
  // integrator pinned by hand): 94.20 % at 1 kHz and 94.19 % at 50 Hz. With the defaults alone
  // (at 1 kHz the file as recorded, its columns named) the CLI must do at least as well
  // (issue 13: >= 94.2 %).
  void empsWithTheDefaultsAt1kHzAnd50Hz() {
    int order = 0;
    const double fast = empsFit(1, order);
    qInfo("EMPS 1 kHz, defaults: order %d, validation fit %.3f %%", order, fast);
    QVERIFY2(fast >= 94.2, qPrintable(QString::number(fast)));
    const double slow = empsFit(20, order);
    qInfo("EMPS 50 Hz, defaults: order %d, validation fit %.3f %%", order, slow);
    QVERIFY2(slow >= 94.2, qPrintable(QString::number(slow)));
  }

  // EMPS as the benchmark gives it: four columns (time, force, position, the loop's reference)
  // and no '# roles:' line. The reader's guess (time first, output last) takes the reference as
  // the output and the position as an input; the failure says so. Named, the columns give the
  // model issue 13 asks for (>= 94.2 %), and validate finds them by the model's names in the
  // validation run's five columns.
  void empsAsRecordedWithItsColumnsNamed() {
    const QString est = QString(kEmpsEstimation);
    const QString val = QString(kEmpsValidation);
    Run r = cli({"identify", "--data", est, "--out", path("guessed.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("inputs force_in_N, position_m; output reference_m; 24841 samples at "
                            "Ts 0.001 s (guessed: the file has no '# roles:' line"),
             qPrintable(r.err));
    QVERIFY(!QFileInfo::exists(path("guessed.json")));

    r = empsIdentifiedAsRecorded();
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.err.contains("time time_s; input force_in_N; output position_m; 24841 samples at Ts "
                            "0.001 s\n"),
             qPrintable(r.err));
    r = cli({"--json", "validate", "--model", path("named.json"), "--data", val, "--strict"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.err.contains("time time_s; input force_in_N; output position_m; 24841 samples at Ts "
                            "0.001 s (the model's names)"),
             qPrintable(r.err));
    const double fit =
        QJsonDocument::fromJson(r.out.toUtf8()).object()["fit_percent"].toArray()[0].toDouble();
    qInfo("EMPS 1 kHz as recorded, columns named: validation fit %.3f %%", fit);
    QVERIFY2(fit >= 94.2, qPrintable(QString::number(fit)));

    // Columns that are not there, or half a choice: named, nothing written.
    r = cli({"identify", "--data", est, "--out", path("bad.json"), "--input", "force", "--output",
             "position_m"});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("no input column 'force' (its columns: time_s, force_in_N, position_m, "
                            "reference_m)"),
             qPrintable(r.err));
    r = cli({"validate", "--model", path("named.json"), "--data", val, "--time", "t"});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("no time column 't'"), qPrintable(r.err));
    r = cli({"identify", "--data", est, "--out", path("bad.json"), "--input", "force_in_N"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--input and --output go together"), qPrintable(r.err));
    r = cli({"identify", "--data", est, "--out", path("bad.json"), "--input", ",", "--output",
             "position_m"});
    QCOMPARE(r.code, 64);
    QVERIFY(!QFileInfo::exists(path("bad.json")));

    // Columns named on a file whose '# roles:' puts time second: time stays the roles' column.
    const QList<QByteArray> lines = lagData(600, false).split('\n');
    QByteArray reordered = "# roles: input, time, output\nu,time,y\n";
    for (int k = 0; k < 600; ++k) {
      const QList<QByteArray> cells = lines[3 + k].split(',');
      reordered += cells[1] + "," + cells[0] + "," + cells[2] + "\n";
    }
    writeText(path("time_second.csv"), reordered);
    r = cli({"identify", "--data", path("time_second.csv"), "--out", path("ts.json"), "--order",
             "1", "--input", "u", "--output", "y"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.err.contains("time time; input u; output y; 600 samples at Ts 0.02 s"),
             qPrintable(r.err));
  }

  // A model identified at another rate than the device's 50 Hz (its file is continuous): track
  // runs it discretised at the device's period and says so. The rig's linear physics written at
  // Ts 0.01 s runs the simulated rig's 2 m step as the same physics written at 0.02 s does.
  void aModelOfAnotherRateRunsAtTheDevicesPeriod() {
    motorlab::ident::ModelFile physics;
    physics.continuous = motorlab::test::rigLinearPhysics();
    physics.inputs = {{"duty", "%"}};
    physics.outputs = {{"position", "m"}, {"speed", "m/s"}};
    const auto finalError = [&](double ts) -> double {
      physics.ts = ts;
      const QString name = QStringLiteral("physics_%1").arg(ts);
      if (motorlab::ident::writeModelJson(physics, path(name + ".json").toStdString()).code !=
          motorlab::ErrorCode::kOk)
        return NAN;
      const Run r = cli({"--json", "track", "--device", "sim", "--model", path(name + ".json"),
                         "--out", path(name + ".csv"), "--duration", "10"});
      if (r.code != 0 ||
          (ts != 0.02) !=
              r.err.contains(QStringLiteral("the model (Ts %1 s) discretised at the device's "
                                            "control period, 0.02 s")
                                 .arg(ts))) {
        qWarning("%s", qPrintable(r.err));
        return NAN;
      }
      QFile recording(path(name + ".csv"));
      if (!recording.open(QIODevice::ReadOnly) ||
          !QString::fromUtf8(recording.readAll()).contains("# Ts: 0.02\n"))
        return NAN;
      return QJsonDocument::fromJson(r.out.toUtf8()).object()["final_error_m"].toDouble();
    };
    const double atDevice = finalError(0.02);
    const double faster = finalError(0.01);
    qInfo("2 m step, the rig's physics at 0.02 s: %.4f m; written at 0.01 s: %.4f m", atDevice,
          faster);
    QVERIFY(std::isfinite(atDevice));
    QVERIFY(std::isfinite(faster));
    QVERIFY2(std::abs(faster - atDevice) < 1e-3, "the same discrete model, to rounding");
    // design and simulate discretise where --ts says (by default at the file's Ts).
    const auto simulated = [&](const QStringList& extra) {
      const Run r =
          cli(QStringList{"--json", "simulate", "--model", path("physics_0.01.json")} + extra);
      return r.code == 0
                 ? QJsonDocument::fromJson(r.out.toUtf8()).object()["settling_time_s"].toDouble()
                 : NAN;
    };
    const Run reference = cli({"--json", "simulate", "--model", path("physics_0.02.json")});
    QCOMPARE(reference.code, 0);
    const double at20ms =
        QJsonDocument::fromJson(reference.out.toUtf8()).object()["settling_time_s"].toDouble();
    const double resampled = simulated({"--ts", "0.02"}), asWritten = simulated({});
    qInfo(
        "simulate, 2 m step settling time: written at 0.02 s %.3f s, at 0.01 s with --ts 0.02 "
        "%.3f s, as written %.3f s",
        at20ms, resampled, asWritten);
    QVERIFY(std::abs(resampled - at20ms) < 1e-9);
    QVERIFY2(std::abs(asWritten - at20ms) > 1e-3, "Np 30 at 10 ms is another controller");
    QCOMPARE(
        cli({"design", "--model", path("physics_0.01.json"), "--ts", "0.02", "--spec", "rms=0.1"})
            .code,
        64);
  }

  // What the reader assumed is said, and the two logs (each its own jitter) are one rate.
  void aLoggersCsvIsReadAsUniformSecondsAndSaysSo() {
    writeText(path("log_est.csv"), loggedLagData(600, 1));
    writeText(path("log_val.csv"), loggedLagData(600, 5));
    Run r = cli({"--json", "identify", "--data", path("log_est.csv"), "--out", path("log.json"),
                 "--order", "1"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.err.contains("time 't_ms' read in ms (its name)"), qPrintable(r.err));
    QVERIFY2(r.err.contains("timestamps jitter by up to"), qPrintable(r.err));
    QVERIFY2(r.err.contains("600 samples at Ts 0.02 s"), qPrintable(r.err));
    r = cli({"--json", "validate", "--model", path("log.json"), "--data", path("log_val.csv"),
             "--min-fit", "95"});
    QVERIFY2(r.code == 0, qPrintable(r.err + r.out));
  }

  void identifyRefusesBadDataWithExitCodesAndMessages() {
    // Too short for any subspace candidate: 65, and it says why once.
    writeText(path("short.csv"), lagData(20, false));
    Run r = cli({"identify", "--data", path("short.csv"), "--out", path("m.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("too few samples: N = 20"), qPrintable(r.err));
    QVERIFY2(r.err.contains("no subspace candidate gave a model"), qPrintable(r.err));
    // A constant input: 65, naming the input.
    writeText(path("const.csv"), lagData(600, true));
    r = cli({"identify", "--data", path("const.csv"), "--out", path("m.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("input 'u' is constant: not persistently exciting"), qPrintable(r.err));
    // Options: an order that is neither auto nor an integer in range, smoothing above Nyquist.
    writeText(path("ok.csv"), lagData(600, false));
    r = cli({"identify", "--data", path("ok.csv"), "--out", path("m.json"), "--order", "2.5"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--order must be an integer in [1, 10] or auto, got '2.5'"),
             qPrintable(r.err));
    r = cli({"identify", "--data", path("ok.csv"), "--out", path("m.json"), "--order", "11"});
    QCOMPARE(r.code, 64);
    r = cli({"identify", "--data", path("ok.csv"), "--out", path("m.json"), "--smooth", "30"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains(
                 "smoothing: 30 Hz must be within 0 (off) and the data's Nyquist frequency 25 Hz"),
             qPrintable(r.err));
    // The same data identify: order auto, the decision printed with --verbose.
    r = cli({"--json", "identify", "--data", path("ok.csv"), "--out", path("m.json"), "--order",
             "auto", "--verbose"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const int order = QJsonDocument::fromJson(r.out.toUtf8()).object()["order"].toInt();
    QVERIFY(order >= 1 && order <= 2);  // a first-order lag (order 2 carries a cancelling pair)
    QVERIFY2(r.err.contains(QStringLiteral("identify: order %1 by ").arg(order)),
             qPrintable(r.err));
    QVERIFY2(r.err.contains(QStringLiteral("identify: candidate MOESP horizon ")),
             qPrintable(r.err));
    QVERIFY2(r.err.contains("(chosen)"),
             qPrintable(r.err));  // the chosen order among its neighbours
  }

  // A model's input offset (ModelFile::input_offset) is applied wherever the host runs the model
  // and reported where the device cannot apply it yet (SET_MODEL carries none).
  void aModelsInputOffsetIsAppliedOrReported() {
    Run r = cli({"experiment", "--device", "sim", "--out", path("rig.csv"), "--duration", "30",
                 "--min-amplitude", "40"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    r = cli({"identify", "--data", path("rig.csv"), "--out", path("rig.json"), "--verbose"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    // The simulated rig's friction is symmetric: the defaults keep no offset, and say so.
    QVERIFY2(r.err.contains("no input offset"), qPrintable(r.err));
    QFile in(path("rig.json"));
    QVERIFY(in.open(QIODevice::ReadOnly));
    QJsonObject doc = QJsonDocument::fromJson(in.readAll()).object();
    QVERIFY(!doc.contains("input_offset"));
    doc["input_offset"] = QJsonArray{1.5};
    writeText(path("offset.json"), QJsonDocument(doc).toJson());
    // validate subtracts it: the offset model on the run shifted by 1.5 % fits exactly as the
    // plain model on the run.
    namespace ident = motorlab::ident;
    auto data = ident::readCsv(path("rig.csv").toStdString());
    QVERIFY(data.ok());
    data.value().u.array() += 1.5;
    QCOMPARE(ident::writeCsv(data.value(), path("shifted.csv").toStdString()).code,
             motorlab::ErrorCode::kOk);
    const auto fit = [&](const QString& model, const QString& csv) {
      const Run v = cli({"--json", "validate", "--model", model, "--data", csv});
      return QJsonDocument::fromJson(v.out.toUtf8())
          .object()["fit_percent"]
          .toArray()[0]
          .toDouble();
    };
    const double plain = fit(path("rig.json"), path("rig.csv"));
    QVERIFY(plain > 95.0);
    QCOMPARE(fit(path("offset.json"), path("shifted.csv")), plain);
    // track runs the device as it is and warns, naming the offset.
    r = cli({"--json", "track", "--device", "sim", "--model", path("offset.json"), "--out",
             path("offset_run.csv"), "--duration", "5"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.err.contains("warning: the device does not apply the model's input offset (1.5 %)"),
             qPrintable(r.err));
    QCOMPARE(QJsonDocument::fromJson(r.out.toUtf8()).object()["warnings"].toArray().size(), 1);
    r = cli({"--json", "track", "--device", "sim", "--model", path("rig.json"), "--out",
             path("plain_run.csv"), "--duration", "5"});
    QVERIFY2(r.code == 0 && !r.err.contains("warning"), qPrintable(r.err));
  }

  void validateWarnsOnDataThatCannotJudgeAndFailsWithStrict() {
    writeText(path("est.csv"), lagData(1500, false));
    QCOMPARE(cli({"identify", "--data", path("est.csv"), "--out", path("lag.json"), "--order", "1"})
                 .code,
             0);
    // Good data: no warning, exit 0 even with --strict.
    writeText(path("val.csv"), lagData(1500, false, 0.5));
    Run r = cli(
        {"--json", "validate", "--model", path("lag.json"), "--data", path("val.csv"), "--strict"});
    QCOMPARE(r.code, 0);
    QVERIFY2(!r.err.contains("warning"), qPrintable(r.err));
    QVERIFY(QJsonDocument::fromJson(r.out.toUtf8()).object()["warnings"].toArray().isEmpty());
    // Ten rows: a warning by default (exit 0), exit 1 with --strict.
    writeText(path("ten.csv"), lagData(10, false, 0.05));
    r = cli({"--json", "validate", "--model", path("lag.json"), "--data", path("ten.csv")});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.err.contains("warning: ") &&
                 r.err.contains("too short to judge the model: 10 samples, at least 50"),
             qPrintable(r.err));
    QCOMPARE(QJsonDocument::fromJson(r.out.toUtf8()).object()["warnings"].toArray().size(), 1);
    r = cli({"validate", "--model", path("lag.json"), "--data", path("ten.csv"), "--strict"});
    QCOMPARE(r.code, 1);
    // A constant input.
    writeText(path("flat.csv"), lagData(600, true));
    r = cli({"validate", "--model", path("lag.json"), "--data", path("flat.csv"), "--strict"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("input 'u' is constant: it excites nothing to judge the model on"),
             qPrintable(r.err));
    // An input that moves only far above the model's band (a 2 s lag, a 12.5 Hz square wave).
    QByteArray fast = "# Ts: 0.02\n# roles: time, input, output\ntime,u,y\n";
    for (int k = 0; k < 1000; ++k)
      fast += QByteArray::number(0.02 * k, 'g', 10) + "," + ((k / 2) % 2 ? "1" : "-1") + ",0\n";
    writeText(path("fast.csv"), fast);
    r = cli({"validate", "--model", path("lag.json"), "--data", path("fast.csv"), "--strict"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("no excitation where the model acts"), qPrintable(r.err));
    // A file that is not data at all, and a model that does not exist: 65.
    writeText(path("junk.csv"), "time,u,y\n0,1,x\n");
    r = cli({"validate", "--model", path("lag.json"), "--data", path("junk.csv")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("junk.csv") && r.err.contains("line 2"), qPrintable(r.err));
    r = cli({"validate", "--model", path("none.json"), "--data", path("val.csv")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("none.json"), qPrintable(r.err));
  }
};

QTEST_GUILESS_MAIN(TestCliIdentify)
#include "test_cli_identify.moc"
