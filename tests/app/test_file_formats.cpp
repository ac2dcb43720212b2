// Every JSON file format through its one reader: model, plant preset, controller, session and
// metrics. For each: the old version's fixture (tests/data/formats) still loads, and a missing
// key, a wrong type, an out-of-range value and a newer version are refused with a message that
// names the file (once), the key and what is allowed.
#include <QDir>
#include <QFile>
#include <QJsonArray>
#include <QTemporaryDir>
#include <QTest>
#include <functional>

#include "app/files/controller_file.hpp"
#include "app/files/metrics_file.hpp"
#include "app/session/session.hpp"
#include "core/common/json_file.hpp"
#include "core/ident/model_file.hpp"
#include "core/plant/preset_json.hpp"
#include "core/protocol/estimator_names.hpp"

using namespace motorlab;
using json_file::Json;

namespace {

const QString kFixtures = QStringLiteral(MOTORLAB_SOURCE_DIR "/tests/data/formats/");

Json fixture(const QString& name) {
  QFile f(name.startsWith('/') ? name : kFixtures + name);
  if (!f.open(QIODevice::ReadOnly)) qFatal("fixture %s missing", qPrintable(name));
  const auto doc = json_file::parse(f.readAll().toStdString());
  if (!doc.ok()) qFatal("fixture %s: %s", qPrintable(name), doc.error().message.c_str());
  return doc.value();
}

// A reader under test: the error message for the file at `path`, empty when it loads.
using Reader = std::function<QString(const QString& path)>;

const Reader kModel = [](const QString& path) {
  const auto m = ident::readModelJson(path.toStdString());
  return m.ok() ? QString() : QString::fromStdString(m.error().message);
};
const Reader kPreset = [](const QString& path) {
  const auto p = plant::loadPreset(path.toStdString());
  return p.ok() ? QString() : QString::fromStdString(p.error().message);
};
const Reader kController = [](const QString& path) {
  app::ControllerFile c;
  QString error;
  return app::readControllerFile(path, c, error) ? QString() : error;
};
const Reader kSession = [](const QString& path) {  // path is the folder's session.json
  app::Session s;
  QString error;
  return s.open(QFileInfo(path).absolutePath(), error) ? QString() : error;
};
const Reader kMetrics = [](const QString& path) {
  QJsonObject m;
  QString error;
  return app::readMetricsFile(path, m, error) ? QString() : error;
};

}  // namespace

class TestFileFormats : public QObject {
  Q_OBJECT

  QTemporaryDir dir_;

  QString write(const Json& doc, const QString& name) {
    const QString path = dir_.filePath(name);
    if (json_file::writeFile(path.toStdString(), doc).code != ErrorCode::kOk)
      qFatal("cannot write");
    return path;
  }
  // The reader's message for `doc` changed by `edit`, which must be exactly PATH: `expected`.
  void refuses(const Reader& read, Json doc, const std::function<void(Json&)>& edit,
               const QString& name, const QString& expected) {
    edit(doc);
    const QString path = write(doc, name);
    const QString got = read(path);
    QVERIFY2(
        got == path + QStringLiteral(": ") + expected,
        qPrintable(QStringLiteral("\n  got      %1\n  expected %2: %3").arg(got, path, expected)));
  }

 private slots:
  void modelFiles() {
    // The paper's own file, as shipped, and the version 1 fixture load.
    QVERIFY(
        kModel(QStringLiteral(MOTORLAB_SOURCE_DIR "/resources/models/paper-eq1.json")).isEmpty());
    const auto old = ident::readModelJson((kFixtures + "model-v1.json").toStdString());
    QVERIFY2(old.ok(), old.ok() ? "" : old.error().message.c_str());
    QCOMPARE(old->ts, 0.02);
    QCOMPARE(old->continuous.A(1, 1), -2.5);
    QCOMPARE(old->x0.size(), Eigen::Index{2});
    QCOMPARE(old->fit_estimation[1], 91.25);
    QCOMPARE(old->dataset[1].second, std::string("11"));
    QVERIFY(!old->friction && !old->armature);  // version 1 has neither
    const Json doc = fixture("model-v1.json");
    refuses(
        kModel, doc, [](Json& j) { j["continuous"].erase("B"); }, "m1.json",
        "continuous.B: missing");
    refuses(
        kModel, doc, [](Json& j) { j["Ts_s"] = "0.02"; }, "m2.json",
        "Ts_s: expected a number, got a string");
    refuses(
        kModel, doc, [](Json& j) { j["Ts_s"] = 0; }, "m3.json",
        "Ts_s: 0 is out of range, allowed in (0, 3600]");
    refuses(
        kModel, doc, [](Json& j) { j["fit_percent"]["estimation"][0] = 120; }, "m4.json",
        "fit_percent.estimation[0]: 120 is out of range, allowed <= 100");
    refuses(
        kModel, doc, [](Json& j) { j["version"] = 3; }, "m5.json",
        "version: 3 is newer than this MotorLab reads (2): update MotorLab");
    refuses(
        kModel, doc, [](Json& j) { j.erase("format"); }, "m6.json", "format: missing");
    // A syntax error names its line and column.
    QFile bad(dir_.filePath("m7.json"));
    QVERIFY(bad.open(QIODevice::WriteOnly));
    bad.write("{\n  \"format\": \"motorlab-model\",\n  \"version\": 1,,\n}\n");
    bad.close();
    QVERIFY2(
        kModel(bad.fileName()).startsWith(bad.fileName() + ": line 3, column 16: syntax error"),
        qPrintable(kModel(bad.fileName())));
  }

  // An empty file and a binary one are named as such by every JSON reader (the parser alone
  // says "unexpected end of input" for both).
  void emptyAndBinaryFilesAreNamedAsSuch() {
    const QString empty = dir_.filePath("empty.json"), binary = dir_.filePath("binary.json");
    QFile e(empty);
    QVERIFY(e.open(QIODevice::WriteOnly));
    e.write(" \n");
    e.close();
    QFile b(binary);
    QVERIFY(b.open(QIODevice::WriteOnly));
    b.write(QByteArray("{\"format\"", 9) + QByteArray(1, '\0') + QByteArray(16, '\xff'));
    b.close();
    for (const Reader& read : {kModel, kPreset, kController, kMetrics}) {
      QCOMPARE(read(empty), empty + ": the file is empty: no JSON in it");
      QCOMPARE(read(binary), binary + ": a NUL byte at offset 9: a binary file, not JSON text");
    }
  }

  void modelFilesBeyondTheLinearFit() {
    // The version 2 fixture (written by hand): the fits beyond the linear model, the armature's
    // optional keys absent.
    const auto fixed = ident::readModelJson((kFixtures + "model-v2.json").toStdString());
    QVERIFY2(fixed.ok(), fixed.ok() ? "" : fixed.error().message.c_str());
    QVERIFY(fixed->friction && fixed->armature);
    QCOMPARE(fixed->friction->friction.levelNegative, -2.4);
    QCOMPARE(fixed->friction->discrete.B(1, 0), 0.0032);
    QCOMPARE(fixed->friction->discrete.ts, 0.02);
    QCOMPARE(fixed->armature->back_emf, 3.846);
    QCOMPARE(fixed->armature->rows, Eigen::Index{0});
    QVERIFY(!fixed->armature->dead_band_estimated);
    // Version 2: the friction-aware fit (its own discrete linear part) and the armature's
    // constants round-trip, and are written as version 2.
    auto m = ident::readModelJson((kFixtures + "model-v1.json").toStdString());
    QVERIFY(m.ok());
    ident::ModelFriction f;
    f.friction.deadBand = 2.0;
    f.friction.levelPositive = 5.5;
    f.friction.levelNegative = -2.5;
    f.discrete = m->discrete().value();
    f.discrete.B *= 1.1;
    f.fit = Eigen::Vector2d(99.5, 98.25);
    m->friction = f;
    ident::MotorFit a;
    a.resistance = 0.6;
    a.inductance = 0.0015;
    a.back_emf = 3.88;
    a.dead_band = 1.95;
    a.dead_band_estimated = true;
    a.residual_rms = 0.07;
    a.rows = 4766;
    m->armature = a;
    const QString path = dir_.filePath("m10.json");
    QVERIFY(ident::writeModelJson(m.value(), path.toStdString()).code == ErrorCode::kOk);
    const auto back = ident::readModelJson(path.toStdString());
    QVERIFY2(back.ok(), back.ok() ? "" : back.error().message.c_str());
    QVERIFY(back->friction && back->armature);
    QCOMPARE(back->friction->friction.levelNegative, -2.5);
    QCOMPARE(back->friction->discrete.B(1, 0), f.discrete.B(1, 0));
    QCOMPARE(back->friction->discrete.ts, 0.02);
    QCOMPARE(back->friction->fit[1], 98.25);
    QCOMPARE(back->armature->resistance, 0.6);
    QCOMPARE(back->armature->back_emf, 3.88);
    QCOMPARE(back->armature->rows, Eigen::Index{4766});
    QVERIFY(back->armature->dead_band_estimated);
    const Json doc = fixture(path);
    QCOMPARE(doc["version"].get<int>(), 2);
    refuses(
        kModel, doc, [](Json& j) { j["friction"]["level_negative"] = 6; }, "m11.json",
        "friction.level_negative: 6 is out of range, allowed <= 5.5");
    refuses(
        kModel, doc, [](Json& j) { j["friction"]["dead_band"] = -1; }, "m12.json",
        "friction.dead_band: -1 is out of range, allowed >= 0");
    refuses(
        kModel, doc,
        [](Json& j) { j["friction"]["discrete"]["B"] = Json::array({Json::array({1})}); },
        "m13.json", "friction.discrete.B: must be 2 x 1, is 1 x 1");
    refuses(
        kModel, doc, [](Json& j) { j["friction"]["levels"] = 1; }, "m14.json",
        "friction.levels: unknown key (known: dead_band, level_positive, level_negative, discrete, "
        "fit_percent)");
    refuses(
        kModel, doc, [](Json& j) { j["armature"]["resistance_ohm"] = 0; }, "m15.json",
        "armature.resistance_ohm: 0 is out of range, allowed > 0");
    refuses(
        kModel, doc, [](Json& j) { j["armature"].erase("back_emf"); }, "m16.json",
        "armature.back_emf: missing");
    refuses(
        kModel, doc, [](Json& j) { j["armature"]["R"] = 0.6; }, "m17.json",
        "armature.R: unknown key (known: resistance_ohm, inductance_h, back_emf, dead_band, "
        "dead_band_estimated, residual_rms_v, rows)");
    refuses(
        kModel, doc, [](Json& j) { j["friction"]["fit_percent"][0] = 101; }, "m18.json",
        "friction.fit_percent[0]: 101 is out of range, allowed <= 100");
  }

  void presetFiles() {
    // Version 0 (no "format"): loads, with what it leaves out listed.
    const auto old = plant::loadPreset((kFixtures + "plant-v0.json").toStdString());
    QVERIFY2(old.ok(), old.ok() ? "" : old.error().message.c_str());
    QCOMPARE(old->params.R, 0.7);
    QCOMPARE(old->params.J, 0.06);
    QCOMPARE(old->params.seed, 3u);
    QVERIFY(std::find(old->warnings.begin(), old->warnings.end(),
                      "plant.supplyResistance: missing, default 0 kept") != old->warnings.end());
    // Version 1, the shipped presets: strict.
    const Json doc = fixture(QStringLiteral(MOTORLAB_SOURCE_DIR "/resources/plants/default.json"));
    QVERIFY(kPreset(write(doc, "p0.json")).isEmpty());
    refuses(
        kPreset, doc, [](Json& j) { j["plant"].erase("J"); }, "p1.json", "plant.J: missing");
    refuses(
        kPreset, doc, [](Json& j) { j["plant"]["countsPerRev"] = "2000"; }, "p2.json",
        "plant.countsPerRev: expected an integer, got a string");
    refuses(
        kPreset, doc, [](Json& j) { j["plant"]["countsPerRev"] = 0; }, "p3.json",
        "plant.countsPerRev: 0 is out of range, allowed an integer in [1, 2147483647]");
    refuses(
        kPreset, doc, [](Json& j) { j["plant"]["deadBand"] = 75; }, "p4.json",
        "plant.deadBand: must be in [0, 50] %");
    refuses(
        kPreset, doc, [](Json& j) { j["plant"]["tauc"] = 0.4; }, "p5.json",
        "plant.tauc: unknown key (known: R, L, Ke, J, b, tauC, wheelRadius, vSupply, deadBand, "
        "supplyResistance, loadTorque, encoderNoiseCounts, speedNoise, maxSubstep, "
        "currentSenseGain, currentSenseOffset, currentSenseNoise, supplySenseRatio, "
        "supplySenseNoise, countsPerRev, seed)");
    refuses(
        kPreset, doc, [](Json& j) { j["version"] = 2; }, "p6.json",
        "version: 2 is newer than this MotorLab reads (1): update MotorLab");
  }

  void controllerFiles() {
    // Version 1 (format, no version; written by the Control page before this one).
    app::ControllerFile old;
    QString error;
    QVERIFY2(app::readControllerFile(kFixtures + "controller-v1.json", old, error),
             qPrintable(error));
    QCOMPARE(old.mpc.np, std::uint8_t{30});
    QCOMPARE(old.mpc.nc, std::uint8_t{4});
    QCOMPARE(old.mpc.rWeight, 0.1f);
    QCOMPARE(old.estimator.kind, protocol::EstimatorKind::kKalman);
    QVERIFY((old.mpc.flags & protocol::SetMpc::kFlagReferencePreview) != 0);
    QCOMPARE(old.kmpc.size(), std::size_t{6});
    // Version 2 (estimator sensorless or kalman) loads; a kind it did not know is refused.
    app::ControllerFile v2;
    QVERIFY2(app::readControllerFile(kFixtures + "controller-v2.json", v2, error),
             qPrintable(error));
    QCOMPARE(v2.estimator.kind, protocol::EstimatorKind::kKalman);
    QCOMPARE(v2.mpc.np, std::uint8_t{30});
    refuses(
        kController, fixture("controller-v2.json"), [](Json& j) { j["estimator"] = "friction"; },
        "c7.json", "estimator: 'friction' is not one of sensorless, kalman");
    refuses(
        kController, fixture("controller-v2.json"),
        [](Json& j) { j["friction_feed_forward"] = true; }, "c8.json",
        "friction_feed_forward: is version 3's (this file says version 2)");
    // Version 3 round-trips, with every estimator of the table.
    for (const protocol::EstimatorName& e : protocol::kEstimatorNames) {
      app::ControllerFile c = old;
      c.estimator.kind = e.kind;
      c.estimator.flags = protocol::SetEstimator::kFlagFrictionFeedForward;
      const QString path = dir_.filePath(QStringLiteral("e-%1.json").arg(e.name));
      QVERIFY2(app::writeControllerFile(c, path, error), qPrintable(error));
      app::ControllerFile back;
      QVERIFY2(app::readControllerFile(path, back, error), qPrintable(error));
      QCOMPARE(back.estimator.kind, e.kind);
      QCOMPARE(back.estimator.flags, protocol::SetEstimator::kFlagFrictionFeedForward);
      QCOMPARE(fixture(path)["estimator"].get<std::string>(), std::string(e.name));
    }
    app::ControllerFile c = old;
    c.mpc.flags |= protocol::SetMpc::kFlagOutputBounds;
    c.mpc.yMin = {-3.0f, -6.0f};
    c.mpc.yMax = {3.0f, 6.0f};
    const QString path = dir_.filePath("c0.json");
    QVERIFY2(app::writeControllerFile(c, path, error), qPrintable(error));
    app::ControllerFile back;
    QVERIFY2(app::readControllerFile(path, back, error), qPrintable(error));
    QVERIFY(back.mpc == c.mpc);
    QVERIFY(back.kmpc == c.kmpc);
    QCOMPARE(back.model, c.model);
    const Json doc = fixture(path);
    QCOMPARE(doc["version"].get<int>(), 3);
    refuses(
        kController, doc, [](Json& j) { j.erase("estimator"); }, "c1.json", "estimator: missing");
    refuses(
        kController, doc, [](Json& j) { j["estimator"] = "ekf"; }, "c9.json",
        "estimator: 'ekf' is not one of sensorless, friction, current, kalman");
    refuses(
        kController, doc, [](Json& j) { j["Np"] = "30"; }, "c2.json",
        "Np: expected an integer, got a string");
    // The file that became Np 44 on the device: now an error with the range.
    refuses(
        kController, doc, [](Json& j) { j["Np"] = 300; }, "c3.json",
        "Np: 300 is out of range, allowed an integer in [1, 60]");
    refuses(
        kController, doc, [](Json& j) { j["Nc"] = 40; }, "c4.json",
        "Nc: 40 is out of range, allowed an integer in [1, 10]");
    refuses(
        kController, doc,
        [](Json& j) {
          j["u_limits_percent"] = Json::array({50, -50});
        },
        "c5.json", "u_limits_percent: the low limit must be below the high one");
    refuses(
        kController, doc, [](Json& j) { j["version"] = 4; }, "c6.json",
        "version: 4 is newer than this MotorLab reads (3): update MotorLab");
  }

  void sessionFiles() {
    QDir(dir_.path()).mkpath("s0");
    const Json doc = fixture("session-v1.json");
    app::Session s;
    QString error;
    QVERIFY2(s.open(QFileInfo(write(doc, "s0/session.json")).absolutePath(), error),
             qPrintable(error));
    QCOMPARE(s.name(), QStringLiteral("bench day"));
    QCOMPARE(s.entries().size(), 2);
    QCOMPARE(s.entries()[1].kind, QStringLiteral("model"));
    QCOMPARE(s.entries()[0].created, QDateTime::fromString("2025-03-01T09:31:00Z", Qt::ISODate));
    int n = 0;
    const auto session = [&](const std::function<void(Json&)>& edit, const QString& expected) {
      const QString folder = QStringLiteral("s%1").arg(++n);
      QDir(dir_.path()).mkpath(folder);
      refuses(kSession, doc, edit, folder + "/session.json", expected);
    };
    session([](Json& j) { j["entries"][0].erase("summary"); }, "entries[0].summary: missing");
    session([](Json& j) { j["entries"] = Json::object(); },
            "entries: expected an array, got an object");
    session([](Json& j) { j["entries"][1]["kind"] = "recipe"; },
            "entries[1].kind: 'recipe' is not one of experiment, model, controller, run");
    session([](Json& j) { j["entries"][1]["path"] = "../elsewhere/model.json"; },
            "entries[1].path: '../elsewhere/model.json' is outside the session folder");
    session([](Json& j) { j["created"] = "yesterday"; },
            "created: 'yesterday' is not an ISO 8601 date and time");
    session([](Json& j) { j["version"] = 2; },
            "version: 2 is newer than this MotorLab reads (1): update MotorLab");
  }

  void metricsFiles() {
    // Version 0 (no "format"; replicate before this one).
    QJsonObject old;
    QString error;
    QVERIFY2(app::readMetricsFile(kFixtures + "metrics-v0.json", old, error), qPrintable(error));
    QCOMPARE(old["tracking"].toObject()["step_sensorless"].toObject()["final_error_m"].toDouble(),
             0.031);
    QCOMPARE(old["mpc"].toObject()["Np"].toInt(), 30);
    // Version 1 round-trips, integers staying integers.
    const QString path = dir_.filePath("x0.json");
    QVERIFY2(app::writeMetricsFile(old, path, error), qPrintable(error));
    QJsonObject back;
    QVERIFY2(app::readMetricsFile(path, back, error), qPrintable(error));
    QCOMPARE(back, old);
    const Json doc = fixture(path);
    QCOMPARE(doc["format"].get<std::string>(), std::string("motorlab-metrics"));
    QVERIFY(doc["mpc"]["Np"].is_number_integer());
    refuses(
        kMetrics, doc, [](Json& j) { j["mpc"].erase("Np"); }, "x1.json", "mpc.Np: missing");
    refuses(
        kMetrics, doc, [](Json& j) { j["identification"]["validation_diverged"] = "no"; },
        "x2.json", "identification.validation_diverged: expected true or false, got a string");
    refuses(
        kMetrics, doc, [](Json& j) { j["identification"]["fit_validation_percent"][0] = 120; },
        "x3.json", "identification.fit_validation_percent[0]: 120 is out of range, allowed <= 100");
    refuses(
        kMetrics, doc, [](Json& j) { j["tracking"]["step_sensorless"]["samples"] = "many"; },
        "x4.json", "tracking.step_sensorless.samples: expected a number, got a string");
    refuses(
        kMetrics, doc,
        [](Json& j) {
          j["model_only"] = {{"step_table1", {{"samples", "many"}, {"final_error_m", 0.1}}},
                             {"sine_preview_table1", {{"rms_error_m", 0.1}}}};
        },
        "x6.json", "model_only.step_table1.samples: expected a number, got a string");
    refuses(
        kMetrics, doc, [](Json& j) { j["version"] = 3; }, "x5.json",
        "version: 3 is newer than this MotorLab reads (2): update MotorLab");
    // Version 1 (before the estimator comparison) loads as it was.
    QJsonObject v1;
    QVERIFY2(app::readMetricsFile(kFixtures + "metrics-v1.json", v1, error), qPrintable(error));
    QCOMPARE(v1, old);
  }

  // Version 2's estimator comparison: every key checked, named when missing, mistyped or out
  // of range; only the table's estimator names as keys; "mismatch" one level deep.
  void metricsEstimatorComparison() {
    QJsonObject m;
    QString error;
    QVERIFY2(app::readMetricsFile(kFixtures + "metrics-v0.json", m, error), qPrintable(error));
    const auto scores = [](double step) {
      return QJsonObject{
          {"step_final_error_m",
           QJsonObject{{"0.2", -step}, {"0.5", step}, {"1", step}, {"2", step}, {"5", step}}},
          {"sine_preview_rms_m", 0.05},
          {"sine_estimate_rms_m", 0.01},
          {"drift_m_per_min", 0.25}};
    };
    QJsonObject friction = scores(0.002);
    friction["mismatch"] = scores(0.02);
    m["estimators"] = QJsonObject{{"sensorless", scores(0.1)}, {"friction", friction}};
    m["estimator_runs"] = QJsonObject{{"step_s", 10}, {"sine_s", 20}, {"drift_s", 60}};
    m["friction_fit"] = QJsonObject{{"dead_band_percent", 2.0},
                                    {"level_positive_percent", 2.5},
                                    {"level_negative_percent", -2.4}};
    m["armature"] = QJsonObject{{"resistance_ohm", 0.6},
                                {"inductance_h", 1.5e-3},
                                {"back_emf_v_s_per_m", 3.877},
                                {"residual_rms_v", 0.03}};
    m["notes"] = QJsonArray{"a note"};
    const QString path = dir_.filePath("e0.json");
    QVERIFY2(app::writeMetricsFile(m, path, error), qPrintable(error));
    QJsonObject back;
    QVERIFY2(app::readMetricsFile(path, back, error), qPrintable(error));
    QCOMPARE(back, m);
    const Json doc = fixture(path);
    QCOMPARE(doc["version"].get<int>(), 2);
    refuses(
        kMetrics, doc,
        [](Json& j) { j["estimators"]["friction"]["step_final_error_m"].erase("5"); }, "e1.json",
        "estimators.friction.step_final_error_m.5: missing");
    refuses(
        kMetrics, doc,
        [](Json& j) { j["estimators"]["sensorless"]["sine_preview_rms_m"] = "small"; }, "e2.json",
        "estimators.sensorless.sine_preview_rms_m: expected a number, got a string");
    refuses(
        kMetrics, doc, [](Json& j) { j["armature"]["resistance_ohm"] = 0; }, "e_r.json",
        "armature.resistance_ohm: 0 is out of range, allowed > 0");
    refuses(
        kMetrics, doc, [](Json& j) { j["estimators"]["sensorless"]["drift_m_per_min"] = -1; },
        "e3.json", "estimators.sensorless.drift_m_per_min: -1 is out of range, allowed >= 0");
    QString known;
    for (const auto& e : protocol::kEstimatorNames)
      known += (known.isEmpty() ? "" : ", ") + QString::fromLatin1(e.name);
    refuses(
        kMetrics, doc, [](Json& j) { j["estimators"]["magic"] = j["estimators"]["sensorless"]; },
        "e4.json", "estimators.magic: not an estimator (" + known + ")");
    refuses(
        kMetrics, doc,
        [](Json& j) { j["estimators"]["friction"]["mismatch"]["mismatch"] = Json::object(); },
        "e5.json",
        "estimators.friction.mismatch.mismatch: unknown key (known: step_final_error_m, "
        "sine_preview_rms_m, sine_estimate_rms_m, drift_m_per_min)");
    refuses(
        kMetrics, doc,
        [](Json& j) { j["estimators"]["friction"]["step_final_error_m"]["3"] = 0.1; }, "e6.json",
        "estimators.friction.step_final_error_m.3: unknown key (known: 0.2, 0.5, 1, 2, 5)");
    refuses(
        kMetrics, doc, [](Json& j) { j["estimator_runs"]["drift_s"] = 0; }, "e7.json",
        "estimator_runs.drift_s: 0 is out of range, allowed > 0");
  }

  void duplicateKeysAreRefused() {
    const auto doc = json_file::parse(R"({"Np": 30, "Np": 300})");
    QVERIFY(!doc.ok());
    QCOMPARE(QString::fromStdString(doc.error().message), QStringLiteral("duplicate key 'Np'"));
  }
};

QTEST_GUILESS_MAIN(TestFileFormats)
#include "test_file_formats.moc"
