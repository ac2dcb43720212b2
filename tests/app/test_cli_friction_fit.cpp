// The friction and current estimators from the command line alone: the identification
// experiment recorded run by run (experiment --excitation) on the simulated device with the
// heavy_load rig, identify --friction-data fitting the friction-aware model and the armature's
// constants beside the linear fit, and track taking them from the model file. Judged against the
// preset's own physics (tests/app/golden/gen_rig_truth.py) and by the encoder; and every missing
// piece refused with its exit code and a message naming it.
#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QTemporaryDir>
#include <QTest>

#include "golden_rig_truth.hpp"
#include "tests/app/run_program.hpp"

namespace {

using motorlab::test::cli;
using motorlab::test::Run;

const QString kPlant = QStringLiteral(MOTORLAB_SOURCE_DIR "/resources/plants/heavy_load.json");

QString describe(const Run& r) {
  return QStringLiteral("exit %1\nstdout: %2\nstderr: %3").arg(r.code).arg(r.out, r.err.right(2000));
}

// A recording without the bridge's current and supply (a board without current sensing): the
// last two columns dropped from the header lines and every row.
bool withoutCurrent(const QString& from, const QString& to) {
  QFile in(from), out(to);
  if (!in.open(QIODevice::ReadOnly) || !out.open(QIODevice::WriteOnly)) return false;
  for (const QByteArray& line : in.readAll().split('\n')) {
    if (line.isEmpty()) continue;
    const bool listed = !line.startsWith('#') || line.startsWith("# units:") ||
                        line.startsWith("# roles:");
    QList<QByteArray> fields = line.split(',');
    if (listed) fields.resize(fields.size() - 2);
    out.write(fields.join(',') + '\n');
  }
  return true;
}

}  // namespace

class TestCliFrictionFit : public QObject {
  Q_OBJECT

  QTemporaryDir dir_;
  QString path(const QString& name) const { return dir_.filePath(name); }

 private slots:
  void initTestCase() {
    // The identification experiment, one run per excitation, as an operator records it.
    for (const char* run : {"random-pwm", "friction-map", "dead-band"}) {
      const Run r = cli({"experiment", "--device", "sim", "--plant", kPlant, "--excitation", run,
                         "--out", path(QStringLiteral("%1.csv").arg(run))});
      QVERIFY2(r.code == 0, qPrintable(describe(r)));
    }
    const Run plain = cli({"identify", "--data", path("random-pwm.csv"), "--smooth", "8", "--out",
                           path("linear.json")});
    QVERIFY2(plain.code == 0, qPrintable(describe(plain)));
  }

  void identifyFitsTheFrictionAndTheArmature() {
    const Run r = cli({"--json", "identify", "--data", path("random-pwm.csv"), "--smooth", "8",
                       "--friction-data", path("friction-map.csv") + "," + path("dead-band.csv"),
                       "--out", path("model.json")});
    QVERIFY2(r.code == 0, qPrintable(describe(r)));
    const QJsonObject o = QJsonDocument::fromJson(r.out.toUtf8()).object();
    const QJsonObject friction = o["friction"].toObject();
    const QJsonObject armature = o["armature"].toObject();
    // The levels within 0.25 % of duty (a tenth of the backward level, the smaller one) of the
    // duty that balances Coulomb friction and the load torque.
    QVERIFY2(std::abs(friction["level_positive_percent"].toDouble() -
                      golden_rig::kLevelPositive) <= 0.25,
             qPrintable(r.out));
    QVERIFY2(std::abs(friction["level_negative_percent"].toDouble() -
                      golden_rig::kLevelNegative) <= 0.25,
             qPrintable(r.out));
    // The dead band to the fine staircase's resolution (0.1 % steps).
    QVERIFY2(std::abs(armature["dead_band_percent"].toDouble() - golden_rig::kDeadBand) <= 0.1,
             qPrintable(r.out));
    // R within 5 % (a quarter of the ±20 % the current estimator must stand), Ke within 2 %.
    QVERIFY2(std::abs(armature["resistance_ohm"].toDouble() / golden_rig::kResistance - 1) <= 0.05,
             qPrintable(r.out));
    QVERIFY2(std::abs(armature["back_emf_v_per_m_s"].toDouble() / golden_rig::kBackEmfPerSpeed -
                      1) <= 0.02,
             qPrintable(r.out));
    // Both fits beside each other, on the same estimation run: the friction-aware one's
    // position fit as good as the linear one's to within a point.
    const double linear = o["fit_estimation_percent"].toArray()[0].toDouble();
    const double aware = friction["fit_estimation_percent"].toArray()[0].toDouble();
    QVERIFY2(aware >= linear - 1.0 && aware <= 100.0, qPrintable(r.out));
    // The text output names them.
    const Run text = cli({"identify", "--data", path("random-pwm.csv"), "--smooth", "8",
                          "--friction-data", path("friction-map.csv") + "," + path("dead-band.csv"),
                          "--out", path("model-text.json")});
    QVERIFY2(text.out.contains(QStringLiteral("linear fit on the estimation data: position %1 %")
                                   .arg(linear, 0, 'f', 2)) &&
                 text.out.contains("friction-aware fit on the estimation data: position ") &&
                 text.out.contains("armature: R "),
             qPrintable(text.out));
  }

  // The friction-aware fit takes the linear model's order (it was 4 whatever --order said).
  void theFrictionAwareFitTakesTheLinearModelsOrder() {
    const Run r = cli({"identify", "--data", path("random-pwm.csv"), "--smooth", "8", "--order",
                       "3", "--friction-data",
                       path("friction-map.csv") + "," + path("dead-band.csv"), "--out",
                       path("model-order3.json")});
    QVERIFY2(r.code == 0, qPrintable(describe(r)));
    QFile file(path("model-order3.json"));
    QVERIFY(file.open(QIODevice::ReadOnly));
    const QJsonObject m = QJsonDocument::fromJson(file.readAll()).object();
    const QJsonObject friction = m["friction"].toObject();
    QCOMPARE(friction["discrete"].toObject()["A"].toArray().size(), 3);
    QCOMPARE(m["continuous"].toObject()["A"].toArray().size(), 3);
    // The levels as at order 4 (identifyFitsTheFrictionAndTheArmature's bound).
    QVERIFY2(std::abs(friction["level_positive"].toDouble() - golden_rig::kLevelPositive) <= 0.25,
             qPrintable(r.out));
    QVERIFY2(std::abs(friction["level_negative"].toDouble() - golden_rig::kLevelNegative) <= 0.25,
             qPrintable(r.out));
  }

  void trackTakesTheFitsFromTheModelFile() {
    // friction: every step within 0.02 m; current: within 0.01 m (issue 14's bounds).
    const std::pair<const char*, double> cases[] = {{"friction", 0.02}, {"current", 0.01}};
    for (const auto& [estimator, bound] : cases) {
      const Run r = cli({"--json", "track", "--device", "sim", "--plant", kPlant, "--model",
                         path("model.json"), "--estimator", estimator, "--amplitude", "0.5",
                         "--out", path(QStringLiteral("track_%1.csv").arg(estimator))});
      QVERIFY2(r.code == 0, qPrintable(describe(r)));
      const QJsonObject m = QJsonDocument::fromJson(r.out.toUtf8()).object();
      QVERIFY2(m["final_error_m"].toDouble() <= bound, qPrintable(estimator + r.out));
    }
  }

  void missingPiecesAreNamed() {
    // No slow low-amplitude segment: the random PWM alone.
    Run r = cli({"identify", "--data", path("random-pwm.csv"), "--friction-data",
                 path("random-pwm.csv"), "--out", path("x1.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("no slow low-amplitude segment") &&
                 r.err.contains("--excitation friction-map"),
             qPrintable(r.err));
    QVERIFY(!QFile::exists(path("x1.json")));
    r = cli({"identify", "--data", path("random-pwm.csv"), "--friction-data", path("nothing.csv"),
             "--out", path("x2.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains(path("nothing.csv")), qPrintable(r.err));
    // A model file without the fits: the options are needed, and named.
    r = cli({"track", "--device", "sim", "--model", path("linear.json"), "--estimator", "friction",
             "--out", path("x3.csv")});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--estimator friction needs --dead-band") &&
                 r.err.contains("identify --friction-data"),
             qPrintable(r.err));
    r = cli({"track", "--device", "sim", "--model", path("linear.json"), "--estimator", "current",
             "--dead-band", "2", "--friction-positive", "5", "--friction-negative", "-2.5", "--out",
             path("x4.csv")});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--estimator current needs --resistance"), qPrintable(r.err));
    r = cli({"track", "--device", "sim", "--model", path("model.json"), "--estimator", "kalman",
             "--resistance", "0.6", "--out", path("x5.csv")});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--resistance is not used by --estimator kalman"), qPrintable(r.err));
    // The identification experiment's runs are fixed.
    r = cli({"experiment", "--device", "sim", "--excitation", "friction-map", "--amplitude", "10",
             "--out", path("x6.csv")});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--amplitude is not used with --excitation"), qPrintable(r.err));
  }

  void recordingsWithoutCurrentFitTheFrictionOnly() {
    for (const char* run : {"random-pwm", "friction-map"})
      QVERIFY(withoutCurrent(path(QStringLiteral("%1.csv").arg(run)),
                             path(QStringLiteral("%1-nocurrent.csv").arg(run))));
    Run r = cli({"--json", "identify", "--data", path("random-pwm-nocurrent.csv"), "--smooth", "8",
                 "--friction-data", path("friction-map-nocurrent.csv"), "--out",
                 path("nocurrent.json")});
    QVERIFY2(r.code == 0, qPrintable(describe(r)));
    QVERIFY2(r.err.contains("no current and supply columns"), qPrintable(r.err));
    const QJsonObject o = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QVERIFY(o.contains("friction"));
    QVERIFY(!o.contains("armature"));
    QCOMPARE(o["friction"].toObject()["dead_band_percent"].toDouble(), 0.0);
    r = cli({"track", "--device", "sim", "--model", path("nocurrent.json"), "--estimator",
             "current", "--out", path("x7.csv")});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("needs --resistance (the armature's constants)"), qPrintable(r.err));
  }
};

QTEST_GUILESS_MAIN(TestCliFrictionFit)
#include "test_cli_friction_fit.moc"
