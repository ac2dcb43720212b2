#include "app/files/metrics_file.hpp"

#include <QJsonArray>
#include <array>
#include <cmath>

#include "core/common/json_file.hpp"
#include "core/protocol/estimator_names.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::app {

namespace {

using json_file::Json;
using json_file::Range;

constexpr const char* kFormat = "motorlab-metrics";
// The step sizes of the estimator comparison [m], as its keys.
constexpr std::array<const char*, 5> kStepSizeKeys{"0.2", "0.5", "1", "2", "5"};
constexpr int kVersion = 2;  // 2: the estimator comparison

// Qt's tree and the file library's, both ways; integral numbers stay integers in the file.
Json toFile(const QJsonValue& v) {
  switch (v.type()) {
    case QJsonValue::Bool:
      return v.toBool();
    case QJsonValue::Double: {
      const double d = v.toDouble();
      if (d == std::floor(d) && std::abs(d) < 9.0e15) return static_cast<std::int64_t>(d);
      return d;
    }
    case QJsonValue::String:
      return v.toString().toStdString();
    case QJsonValue::Array: {
      Json a = Json::array();
      for (const QJsonValue& e : v.toArray()) a.push_back(toFile(e));
      return a;
    }
    case QJsonValue::Object: {
      Json o = Json::object();
      const QJsonObject obj = v.toObject();
      for (auto it = obj.begin(); it != obj.end(); ++it)
        o[it.key().toStdString()] = toFile(it.value());
      return o;
    }
    default:
      return nullptr;
  }
}

QJsonValue fromFile(const Json& j) {
  if (j.is_boolean()) return j.get<bool>();
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) return QString::fromStdString(j.get<std::string>());
  if (j.is_array()) {
    QJsonArray a;
    for (const Json& e : j) a.append(fromFile(e));
    return a;
  }
  if (j.is_object()) {
    QJsonObject o;
    for (const auto& [k, v] : j.items()) o.insert(QString::fromStdString(k), fromFile(v));
    return o;
  }
  return QJsonValue::Null;
}

// Every leaf under n is a number (metrics tables: objects of numbers, arrays of them).
void numbersOnly(const json_file::Node& n) {
  // After the first problem the reader hands out absent nodes: nothing more to check.
  if (n.absent()) return;
  const Json& j = *n.json();
  if (j.is_object()) {
    for (const std::string& k : n.keys()) numbersOnly(n.get(k));
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < n.size(); ++i) numbersOnly(n.at(i));
  } else {
    n.number();
  }
}

const Range kFit = Range::atMost(100);  // [%]; a poor model's fit is very negative

// One estimator's scores (and its "mismatch" block's, without a further one).
void estimatorScores(const json_file::Node& e, bool mismatchAllowed) {
  std::vector<std::string_view> keys{"step_final_error_m", "sine_preview_rms_m",
                                     "sine_estimate_rms_m", "drift_m_per_min"};
  if (mismatchAllowed) keys.push_back("mismatch");
  e.onlyKeys(keys);
  const json_file::Node steps = e.get("step_final_error_m");
  steps.onlyKeys({kStepSizeKeys.begin(), kStepSizeKeys.end()});
  for (const char* size : kStepSizeKeys) steps.get(size).number();  // signed: encoder − target
  e.get("sine_preview_rms_m").number(Range::atLeast(0));
  e.get("sine_estimate_rms_m").number(Range::atLeast(0));
  e.get("drift_m_per_min").number(Range::atLeast(0));
  if (mismatchAllowed) {
    if (const json_file::Node m = e.find("mismatch"); !m.absent()) estimatorScores(m, false);
  }
}

bool fromDocument(const Json& doc, QJsonObject& out, QString& error) {
  json_file::Problem problem;
  const json_file::Node root(doc, problem);
  // Version 0: the files before the format key.
  if (root.has("format") || !doc.is_object()) json_file::formatVersion(root, kFormat, kVersion);
  root.onlyKeys({"format", "version", "device", "schedule", "mpc", "identification", "tracking",
                 "retried_runs", "model_only", "figures", "estimators", "estimator_runs",
                 "friction_fit", "armature", "notes"});
  root.get("device").string();
  root.get("schedule").choice({"paper", "short"});

  const json_file::Node mpc = root.get("mpc");
  mpc.onlyKeys({"Np", "Nc", "Ts_s", "R", "output_weights", "duty_limits_percent"});
  mpc.get("Np").integer(1, protocol::kMaxNp);
  mpc.get("Nc").integer(1, protocol::kMaxNc);
  mpc.get("Ts_s").number(Range{0, 3600, true});
  mpc.get("R").number(Range::above(0));
  mpc.get("output_weights").numbers(Range::atLeast(0));
  mpc.get("duty_limits_percent").numbers(Range::between(-100, 100));

  const json_file::Node id = root.get("identification");
  id.onlyKeys({"order", "fit_estimation_percent", "fit_validation_percent", "validation_diverged",
               "fit_validation_by_length"});
  id.get("order").integer(1, 64);
  id.get("fit_estimation_percent").numbers(kFit);
  id.get("fit_validation_percent").numbers(kFit);
  id.get("validation_diverged").boolean();
  if (const json_file::Node byLength = id.find("fit_validation_by_length"); !byLength.absent()) {
    for (std::size_t i = 0; i < byLength.size(); ++i) {
      const json_file::Node e = byLength.at(i);
      e.onlyKeys({"seconds", "fit_percent"});
      e.get("seconds").number(Range::above(0));
      e.get("fit_percent").numbers(kFit);
    }
  }

  const json_file::Node tracking = root.get("tracking");
  for (const std::string& run : tracking.keys()) numbersOnly(tracking.get(run));
  const json_file::Node retried = root.get("retried_runs");
  for (std::size_t i = 0; i < retried.size(); ++i) {
    retried.at(i).onlyKeys({"run", "reason"});
    retried.at(i).get("run").string();
    retried.at(i).get("reason").string();
  }
  if (const json_file::Node modelOnly = root.find("model_only"); !modelOnly.absent()) {
    numbersOnly(modelOnly);
  }
  // The estimator comparison (files before it have none of these).
  if (const json_file::Node estimators = root.find("estimators"); !estimators.absent()) {
    for (const std::string& name : estimators.keys()) {
      protocol::EstimatorKind kind{};
      if (!protocol::estimatorFromName(name, kind)) {
        std::string known;
        for (const auto& e : protocol::kEstimatorNames)
          known += std::string(known.empty() ? "" : ", ") + e.name;
        estimators.get(name).fail("not an estimator (" + known + ")");
        continue;
      }
      estimatorScores(estimators.get(name), true);
    }
  }
  if (const json_file::Node runs = root.find("estimator_runs"); !runs.absent()) {
    runs.onlyKeys({"step_s", "sine_s", "drift_s", "friction_feed_forward"});
    for (const char* key : {"step_s", "sine_s", "drift_s"}) runs.get(key).number(Range::above(0));
    if (const json_file::Node ff = runs.find("friction_feed_forward"); !ff.absent()) ff.boolean();
  }
  if (const json_file::Node fit = root.find("friction_fit"); !fit.absent()) {
    fit.onlyKeys({"dead_band_percent", "level_positive_percent", "level_negative_percent"});
    fit.get("dead_band_percent").number(Range::between(0, 100));
    fit.get("level_positive_percent").number(Range::between(-100, 100));
    fit.get("level_negative_percent").number(Range::between(-100, 100));
  }
  if (const json_file::Node motor = root.find("armature"); !motor.absent()) {
    motor.onlyKeys({"resistance_ohm", "inductance_h", "back_emf_v_s_per_m", "residual_rms_v"});
    motor.get("resistance_ohm").number(Range::above(0));
    motor.get("inductance_h").number(Range::atLeast(0));
    motor.get("back_emf_v_s_per_m").number(Range::above(0));
    motor.get("residual_rms_v").number(Range::atLeast(0));
  }
  if (const json_file::Node notes = root.find("notes"); !notes.absent()) {
    for (std::size_t i = 0; i < notes.size(); ++i) notes.at(i).string();
  }
  const json_file::Node figures = root.get("figures");
  for (std::size_t i = 0; i < figures.size(); ++i) {
    const json_file::Node f = figures.at(i);
    f.onlyKeys({"name", "title", "caption", "csv", "png"});
    for (const char* key : {"name", "title", "caption", "csv"}) f.get(key).string();
    f.find("png").string();
  }
  if (!problem.ok()) {
    error = QString::fromStdString(problem.message);
    return false;
  }
  QJsonObject metrics = fromFile(doc).toObject();
  metrics.remove(QStringLiteral("format"));
  metrics.remove(QStringLiteral("version"));
  out = metrics;
  return true;
}

}  // namespace

bool writeMetricsFile(const QJsonObject& metrics, const QString& path, QString& error) {
  Json doc{{"format", kFormat}, {"version", kVersion}};
  const Json body = toFile(metrics);
  for (const auto& [k, v] : body.items()) {
    if (k != "format" && k != "version") doc[k] = v;
  }
  const Error e = json_file::writeFile(path.toStdString(), doc);
  if (e.code == ErrorCode::kOk) return true;
  error = QStringLiteral("%1: %2").arg(path, QString::fromStdString(e.message));
  return false;
}

bool metricsFromJson(const std::string& text, QJsonObject& metrics, QString& error) {
  const auto doc = json_file::parse(text);
  if (!doc.ok()) {
    error = QString::fromStdString(doc.error().message);
    return false;
  }
  return fromDocument(doc.value(), metrics, error);
}

bool readMetricsFile(const QString& path, QJsonObject& metrics, QString& error) {
  const auto doc = json_file::readFile(path.toStdString());
  QString why = doc.ok() ? QString() : QString::fromStdString(doc.error().message);
  if (doc.ok() && fromDocument(doc.value(), metrics, why)) return true;
  error = QStringLiteral("%1: %2").arg(path, why);
  return false;
}

}  // namespace motorlab::app
