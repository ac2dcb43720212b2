#include "app/files/controller_file.hpp"

#include "core/common/json_file.hpp"
#include "core/protocol/estimator_names.hpp"

namespace motorlab::app {

namespace {

using json_file::Json;
using json_file::Range;

constexpr const char* kFormat = "motorlab-controller";
constexpr int kVersion = 3;  // 3: any estimator of the table (2: sensorless, kalman)

Json pair(float a, float b) {
  return Json::array({a, b});
}

// [lo, hi] with both in `range` and lo < hi.
void readLimits(const json_file::Node& n, const Range& range, float& lo, float& hi) {
  const std::vector<double> v = n.numbers(range);
  if (v.empty()) return;
  if (v.size() != 2) return n.fail("must be [low, high]");
  if (!(v[0] < v[1])) return n.fail("the low limit must be below the high one");
  lo = static_cast<float>(v[0]);
  hi = static_cast<float>(v[1]);
}

bool fromDocument(const Json& doc, ControllerFile& out, QString& error) {
  json_file::Problem problem;
  const json_file::Node root(doc, problem);
  // Version 1 files carry the format but no version.
  const int version = root.has("format") && !root.has("version")
                          ? (root.get("format").choice({kFormat}), 1)
                          : json_file::formatVersion(root, kFormat, kVersion);
  root.onlyKeys({"format", "version", "Np", "Nc", "R", "output_weights", "u_limits_percent",
                 "du_limits_percent", "reference_preview", "y_min", "y_max", "estimator", "Ts_s",
                 "constraints", "Ky", "Kmpc", "model", "friction_feed_forward"});
  if (version < 3 && root.has("friction_feed_forward"))
    root.get("friction_feed_forward").fail("is version 3's (this file says version " +
                                           std::to_string(version) + ")");
  ControllerFile c;
  protocol::SetMpc& m = c.mpc;
  m.np = static_cast<std::uint8_t>(root.get("Np").integer(1, protocol::kMaxNp));
  const json_file::Node nc = root.get("Nc");
  m.nc = static_cast<std::uint8_t>(nc.integer(1, protocol::kMaxNc));
  if (problem.ok() && m.nc > m.np) nc.fail("must not exceed Np (" + std::to_string(m.np) + ")");
  m.rWeight = static_cast<float>(root.get("R").number(Range::above(0)));
  const json_file::Node weights = root.get("output_weights");
  const std::vector<double> w = weights.numbers(Range::atLeast(0));
  if (problem.ok() && (w.empty() || w.size() > protocol::kMaxNy)) {
    weights.fail("needs 1 to " + std::to_string(protocol::kMaxNy) + " weights");
  }
  for (std::size_t i = 0; i < w.size() && i < protocol::kMaxNy; ++i) {
    m.outputWeight[i] = static_cast<float>(w[i]);
  }
  readLimits(root.get("u_limits_percent"), Range::between(-100, 100), m.uMin, m.uMax);
  readLimits(root.get("du_limits_percent"), Range::between(-200, 200), m.duMin, m.duMax);
  const auto optional = [&](std::string_view key) {
    return version >= 2 ? root.get(key) : root.find(key);
  };
  if (optional("reference_preview").boolean(false))
    m.flags |= protocol::SetMpc::kFlagReferencePreview;
  if (root.has("y_min") || root.has("y_max")) {
    const std::vector<double> lo = root.get("y_min").numbers(), hi = root.get("y_max").numbers();
    if (problem.ok() && (lo.size() != protocol::kMaxNy || hi.size() != protocol::kMaxNy)) {
      root.get("y_min").fail("y_min and y_max need " + std::to_string(protocol::kMaxNy) +
                             " bounds each");
    }
    for (std::size_t i = 0; problem.ok() && i < protocol::kMaxNy; ++i) {
      if (!(lo[i] < hi[i])) root.get("y_min").fail("each bound must be below its y_max");
      m.yMin[i] = static_cast<float>(lo[i]);
      m.yMax[i] = static_cast<float>(hi[i]);
    }
    m.flags |= protocol::SetMpc::kFlagOutputBounds;
  }
  if (version >= 3) {
    const json_file::Node estimator = root.get("estimator");
    const std::string name = estimator.string();
    if (problem.ok() && !protocol::estimatorFromName(name, c.estimator.kind)) {
      std::string known;
      for (const protocol::EstimatorName& e : protocol::kEstimatorNames)
        known += std::string(known.empty() ? "" : ", ") + e.name;
      estimator.fail("'" + name + "' is not one of " + known);
    }
    if (optional("friction_feed_forward").boolean(false))
      c.estimator.flags |= protocol::SetEstimator::kFlagFrictionFeedForward;
  } else {
    c.estimator.kind =
        optional("estimator").choice({"sensorless", "kalman"}, "sensorless") == "kalman"
            ? protocol::EstimatorKind::kKalman
            : protocol::EstimatorKind::kSensorless;
  }
  c.ts = root.get("Ts_s").number(Range{0, 3600, true});
  c.constraints = static_cast<int>(root.get("constraints").integer(0, 100000));
  c.ky = root.get("Ky").numbers();
  c.kmpc = root.get("Kmpc").numbers();
  c.model = QString::fromStdString(optional("model").string());
  if (!problem.ok()) {
    error = QString::fromStdString(problem.message);
    return false;
  }
  out = c;
  return true;
}

}  // namespace

namespace {

Json toDocument(const ControllerFile& c) {
  const protocol::SetMpc& m = c.mpc;
  Json doc{{"format", kFormat},
           {"version", kVersion},
           {"Np", m.np},
           {"Nc", m.nc},
           {"R", m.rWeight},
           {"output_weights", pair(m.outputWeight[0], m.outputWeight[1])},
           {"u_limits_percent", pair(m.uMin, m.uMax)},
           {"du_limits_percent", pair(m.duMin, m.duMax)},
           {"reference_preview", (m.flags & protocol::SetMpc::kFlagReferencePreview) != 0}};
  if ((m.flags & protocol::SetMpc::kFlagOutputBounds) != 0) {
    doc["y_min"] = pair(m.yMin[0], m.yMin[1]);
    doc["y_max"] = pair(m.yMax[0], m.yMax[1]);
  }
  doc["estimator"] = protocol::estimatorName(c.estimator.kind);
  doc["friction_feed_forward"] =
      (c.estimator.flags & protocol::SetEstimator::kFlagFrictionFeedForward) != 0;
  doc["Ts_s"] = c.ts;
  doc["constraints"] = c.constraints;
  doc["Ky"] = c.ky;
  doc["Kmpc"] = c.kmpc;
  doc["model"] = c.model.toStdString();
  return doc;
}

}  // namespace

std::string controllerToJson(const ControllerFile& c) {
  return json_file::dump(toDocument(c));
}

bool controllerFromJson(const std::string& text, ControllerFile& out, QString& error) {
  const auto doc = json_file::parse(text);
  if (!doc.ok()) {
    error = QString::fromStdString(doc.error().message);
    return false;
  }
  return fromDocument(doc.value(), out, error);
}

bool writeControllerFile(const ControllerFile& c, const QString& path, QString& error) {
  const Error e = json_file::writeFile(path.toStdString(), toDocument(c));
  if (e.code == ErrorCode::kOk) return true;
  error = QStringLiteral("%1: %2").arg(path, QString::fromStdString(e.message));
  return false;
}

bool readControllerFile(const QString& path, ControllerFile& out, QString& error) {
  const auto doc = json_file::readFile(path.toStdString());
  QString why = doc.ok() ? QString() : QString::fromStdString(doc.error().message);
  if (doc.ok() && fromDocument(doc.value(), out, why)) return true;
  error = QStringLiteral("%1: %2").arg(path, why);
  return false;
}

}  // namespace motorlab::app
