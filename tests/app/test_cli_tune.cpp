// motorlab-cli design --spec on the simulated rig's own identified model (a 60 s random-PWM
// experiment and an order-4 fit, as the operator makes them): with the kalman (encoder)
// estimator the search finds weights meeting overshoot <= 10 %, settling <= 3 s and a 2 m,
// 10 s sine (preview) RMS <= 0.03 m, and the device, tracking with those weights, meets them
// too, judged by the encoder (motorlab-cli track: a run independent of the search's rig
// preview). With the sensorless estimator the same search reports what it reaches. A malformed
// spec is refused naming the key and what it allows.
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTemporaryDir>
#include <QTest>

#include "tests/app/run_program.hpp"

namespace {

using motorlab::test::cli;
using motorlab::test::Run;

// The issue's spec: Must show 3 of issue 15.
constexpr double kOvershootPercent = 10.0;
constexpr double kSettlingS = 3.0;
constexpr double kSineRmsM = 0.03;
const QString kSpec = QStringLiteral("overshoot=10,settling=3,rms=0.03");

}  // namespace

class TestCliTune : public QObject {
  Q_OBJECT

  QTemporaryDir m_dir;
  QString m_model;

  QString path(const char* name) const { return m_dir.filePath(QString::fromLatin1(name)); }

 private slots:
  void initTestCase() {
    QVERIFY(m_dir.isValid());
    Run r = cli({"experiment", "--device", "sim", "--duration", "60", "--out", path("est.csv")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    m_model = path("model.json");
    r = cli({"identify", "--data", path("est.csv"), "--out", m_model});
    QVERIFY2(r.code == 0, qPrintable(r.err));
  }

  void kalmanMeetsTheSpecOnTheRigAndOnTheDevice() {
    const Run r = cli({"--json", "design", "--model", m_model, "--spec", kSpec, "--estimator",
                       "kalman", "--preview", "--out", path("tuned.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err + r.out));
    const QJsonObject doc = QJsonDocument::fromJson(r.out.toUtf8()).object();
    const QJsonObject tune = doc["tune"].toObject();
    QVERIFY(tune["met"].toBool());
    QCOMPARE(tune["spec"].toString(), kSpec);
    qInfo("%s", qPrintable(tune["summary"].toString()));
    const QJsonObject best = tune["candidates"].toArray().first().toObject();
    QVERIFY(best["meets"].toBool());
    const QJsonObject rig = best["rig"].toObject();
    QVERIFY(rig["overshoot_percent"].toDouble() <= kOvershootPercent);
    QVERIFY(rig["settling_time_s"].toDouble(-1) >= 0 && rig["settling_time_s"].toDouble() <= kSettlingS);
    QVERIFY(rig["sine_rms_error_m"].toDouble() <= kSineRmsM);
    // The controller written is the best weight set.
    QCOMPARE(doc["controller"].toObject()["R"].toDouble(), best["R"].toDouble());

    // The device with those weights, judged by its encoder, meets the spec as well.
    const QStringList weights = {"--model", m_model, "--estimator", "kalman", "--preview",
                                 "--np", QString::number(best["Np"].toInt()), "--nc",
                                 QString::number(best["Nc"].toInt()), "--r",
                                 QString::number(best["R"].toDouble(), 'g', 9), "--weight-speed",
                                 QString::number(best["speed_weight"].toDouble(), 'g', 9)};
    Run step = cli(QStringList{"--json", "track", "--device", "sim", "--out", path("step.csv"),
                               "--reference", "step", "--duration", "15"} + weights);
    QVERIFY2(step.code == 0, qPrintable(step.err));
    const QJsonObject s = QJsonDocument::fromJson(step.out.toUtf8()).object();
    Run sine = cli(QStringList{"--json", "track", "--device", "sim", "--out", path("sine.csv"),
                               "--reference", "sine", "--period", "10", "--duration", "20"} +
                   weights);
    QVERIFY2(sine.code == 0, qPrintable(sine.err));
    const QJsonObject si = QJsonDocument::fromJson(sine.out.toUtf8()).object();
    qInfo("device, kalman, R %g, speed weight %g: step overshoot %.1f %%, settling %.2f s; "
          "sine RMS %.4f m",
          best["R"].toDouble(), best["speed_weight"].toDouble(),
          s["overshoot_percent"].toDouble(), s["settling_time_s"].toDouble(),
          si["rms_error_m"].toDouble());
    QVERIFY(s["overshoot_percent"].toDouble(1e9) <= kOvershootPercent);
    QVERIFY(s["settling_time_s"].toDouble(-1) >= 0 &&
            s["settling_time_s"].toDouble() <= kSettlingS);
    QVERIFY(si["rms_error_m"].toDouble(1e9) <= kSineRmsM);
  }

  void sensorlessReportsWhatItReaches() {
    const Run r = cli({"--json", "design", "--model", m_model, "--spec", kSpec, "--estimator",
                       "sensorless", "--preview"});
    QVERIFY2(r.code == 0 || r.code == 1, qPrintable(r.err));  // 1: the spec is not met
    const QJsonObject tune = QJsonDocument::fromJson(r.out.toUtf8()).object()["tune"].toObject();
    const QString summary = tune["summary"].toString();
    qInfo("sensorless: %s", qPrintable(summary));
    QCOMPARE(r.code == 0, tune["met"].toBool());
    QVERIFY(tune["rig_runs"].toInt() > 0);
    const QJsonObject best = tune["candidates"].toArray().first().toObject();
    QVERIFY(best.contains("rig"));
    QVERIFY(tune["met"].toBool() || !best["misses"].toArray().isEmpty());
    QVERIFY(summary.contains(tune["met"].toBool() ? QStringLiteral(" meets ")
                                                  : QStringLiteral("the closest")));
  }

  void malformedSpecsAreRefusedNamingTheKey() {
    Run r = cli({"design", "--model", m_model, "--spec", "overshoot=abc"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains(QStringLiteral("--spec: overshoot")), qPrintable(r.err));
    r = cli({"design", "--model", m_model, "--spec", "wobble=3"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains(QStringLiteral("wobble")), qPrintable(r.err));
    r = cli({"design", "--model", m_model, "--rig-runs", "3"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains(QStringLiteral("--rig-runs needs --spec")), qPrintable(r.err));
  }
};

QTEST_GUILESS_MAIN(TestCliTune)
#include "test_cli_tune.moc"
