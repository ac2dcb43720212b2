#include "core/ident/model_file.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>

#include "core/common/json_file.hpp"

namespace motorlab::ident {
namespace {

using json_file::Json;

constexpr const char* kFormat = "motorlab-model";
constexpr int kVersion = 2;  // 2: "friction" and "armature"

// Shortest text that reads back as the same double (the exports are meant to round-trip).
std::string formatNumber(double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

Json matrixJson(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(m(r, c));
    rows.push_back(std::move(row));
  }
  return rows;
}

Json vectorJson(const Eigen::VectorXd& v) {
  Json a = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

Json channelsJson(const std::vector<Channel>& cs) {
  Json a = Json::array();
  for (const auto& c : cs) a.push_back(Json{{"name", c.name}, {"unit", c.unit}});
  return a;
}

// A matrix of rows x cols (negative: any); [] is an empty matrix.
Eigen::MatrixXd readMatrix(const json_file::Node& n, int rows, int cols) {
  const auto v = n.matrix(rows, cols);
  Eigen::MatrixXd out(static_cast<Eigen::Index>(v.size()),
                      v.empty() ? std::max(cols, 0) : static_cast<Eigen::Index>(v[0].size()));
  for (std::size_t r = 0; r < v.size(); ++r) {
    for (std::size_t c = 0; c < v[r].size(); ++c) {
      out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = v[r][c];
    }
  }
  return out;
}

Eigen::VectorXd readVector(const json_file::Node& n, const json_file::Range& range = {}) {
  if (n.absent()) return {};
  const std::vector<double> v = n.numbers(range);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

std::vector<Channel> readChannels(const json_file::Node& n) {
  std::vector<Channel> out;
  if (n.absent()) return out;
  for (std::size_t i = 0; i < n.size(); ++i) {
    const json_file::Node c = n.at(i);
    c.onlyKeys({"name", "unit"});
    out.push_back({c.get("name").string(), c.get("unit").string()});
  }
  return out;
}

std::string octMatrix(const Eigen::MatrixXd& m) {
  std::string s = "[";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) s += (c ? ", " : "") + formatNumber(m(r, c));
    if (r + 1 < m.rows()) s += "; ";
  }
  return s + "]";
}

std::string quoted(const std::string& s, char q) {
  std::string out(1, q);
  for (char c : s) {
    if (c == q) out += q;  // Octave doubles the quote
    out += c;
  }
  return out + q;
}

std::string cArray(const std::string& name, const Eigen::MatrixXd& m) {
  std::string s = "static const double " + name + "[" +
                  std::to_string(std::max<Eigen::Index>(1, m.size())) + "] = {";
  if (m.size() == 0) s += "0";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    s += "\n   ";
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      s += ' ';
      s += formatNumber(m(r, c));
      s += ',';
    }
  }
  return s + "\n};\n";
}

}  // namespace

Expected<model::StateSpaceXd> ModelFile::discrete() const {
  model::StateSpaceXd d;
  if (Status s = model::c2dZoh(continuous, ts, d); !s.ok())
    return makeError(s.code, std::string("model file: ") + s.message);
  return d;
}

namespace {

Expected<Json> modelToDocument(const ModelFile& m) {
  if (Status s = model::validate(m.continuous); !s.ok())
    return makeError(s.code, std::string("model file: ") + s.message);
  Expected<model::StateSpaceXd> d = m.discrete();
  if (!d.ok()) return d.error();
  Json root{{"format", kFormat}, {"version", kVersion}, {"method", m.method}};
  root["inputs"] = channelsJson(m.inputs);
  root["outputs"] = channelsJson(m.outputs);
  root["continuous"] = Json{{"A", matrixJson(m.continuous.A)},
                            {"B", matrixJson(m.continuous.B)},
                            {"C", matrixJson(m.continuous.C)},
                            {"D", matrixJson(m.continuous.D)}};
  root["Ts_s"] = m.ts;
  if (m.input_offset.size() > 0) root["input_offset"] = vectorJson(m.input_offset);
  root["discrete"] = Json{{"A", matrixJson(d->A)}, {"B", matrixJson(d->B)},
                          {"C", matrixJson(d->C)}, {"D", matrixJson(d->D)},
                          {"K", matrixJson(m.K)},  {"x0", vectorJson(m.x0)}};
  root["fit_percent"] =
      Json{{"estimation", vectorJson(m.fit_estimation)}, {"validation", vectorJson(m.fit_validation)}};
  Json provenance = Json::object();
  for (const auto& kv : m.dataset) provenance[kv.first] = kv.second;
  root["dataset"] = std::move(provenance);
  if (!m.notes.empty()) root["notes"] = m.notes;
  if (m.friction) {
    const ModelFriction& f = *m.friction;
    if (Status s = estimate::validate(f.friction); !s.ok())
      return makeError(s.code, std::string("model file: ") + s.message);
    if (Status s = model::validate(f.discrete); !s.ok())
      return makeError(s.code, std::string("model file: friction: ") + s.message);
    if (f.discrete.nu() != m.continuous.nu() || f.discrete.ny() != m.continuous.ny())
      return makeError(ErrorCode::kDimensionMismatch,
                       "model file: the friction-aware fit's inputs and outputs differ from the "
                       "model's");
    for (const auto* v : {&f.discrete.A, &f.discrete.B, &f.discrete.C, &f.discrete.D}) {
      if (!v->allFinite())
        return makeError(ErrorCode::kNotFinite, "model file: friction: a matrix is not finite");
    }
    root["friction"] = Json{{"dead_band", f.friction.deadBand},
                            {"level_positive", f.friction.levelPositive},
                            {"level_negative", f.friction.levelNegative},
                            {"discrete", Json{{"A", matrixJson(f.discrete.A)},
                                              {"B", matrixJson(f.discrete.B)},
                                              {"C", matrixJson(f.discrete.C)},
                                              {"D", matrixJson(f.discrete.D)}}},
                            {"fit_percent", vectorJson(f.fit)}};
  }
  if (m.armature) {
    const MotorFit& a = *m.armature;
    for (double v : {a.resistance, a.inductance, a.back_emf, a.dead_band, a.residual_rms}) {
      if (!std::isfinite(v))
        return makeError(ErrorCode::kNotFinite, "model file: an armature constant is not finite");
    }
    if (a.resistance <= 0 || a.back_emf <= 0 || a.inductance < 0 || a.dead_band < 0)
      return makeError(ErrorCode::kInvalidArgument,
                       "model file: the armature needs R > 0, Ke > 0, L >= 0 and a dead band >= 0");
    root["armature"] = Json{{"resistance_ohm", a.resistance},
                            {"inductance_h", a.inductance},
                            {"back_emf", a.back_emf},
                            {"dead_band", a.dead_band},
                            {"dead_band_estimated", a.dead_band_estimated},
                            {"residual_rms_v", a.residual_rms},
                            {"rows", static_cast<std::int64_t>(a.rows)}};
  }
  for (const auto* v : {&m.K, &m.continuous.A, &m.continuous.B, &m.continuous.C, &m.continuous.D}) {
    if (!v->allFinite()) return makeError(ErrorCode::kNotFinite, "model file: a matrix is not finite");
  }
  if (!m.x0.allFinite() || !m.input_offset.allFinite() || !m.fit_estimation.allFinite() ||
      !m.fit_validation.allFinite() ||
      !std::isfinite(m.ts)) {
    return makeError(ErrorCode::kNotFinite, "model file: x0, Ts or a fit is not finite");
  }
  return root;
}

// "friction" (version 2): its linear part has the model's inputs and outputs, any order.
ModelFriction readFriction(const json_file::Node& f, const ModelFile& m) {
  f.onlyKeys({"dead_band", "level_positive", "level_negative", "discrete", "fit_percent"});
  ModelFriction out;
  out.friction.deadBand = f.get("dead_band").number(json_file::Range::atLeast(0));
  out.friction.levelPositive = f.get("level_positive").number();
  const json_file::Node negative = f.get("level_negative");
  out.friction.levelNegative = negative.number(json_file::Range::atMost(out.friction.levelPositive));
  const json_file::Node d = f.get("discrete");
  d.onlyKeys({"A", "B", "C", "D"});
  const auto nu = static_cast<int>(m.continuous.nu());
  const auto ny = static_cast<int>(m.continuous.ny());
  const Eigen::MatrixXd a = readMatrix(d.get("A"), -1, -1);
  const auto n = static_cast<int>(a.rows());
  if (n < 1 || a.cols() != n) d.get("A").fail("must be square and non-empty");
  out.discrete.A = a;
  out.discrete.B = readMatrix(d.get("B"), n, nu);
  out.discrete.C = readMatrix(d.get("C"), ny, n);
  out.discrete.D = readMatrix(d.get("D"), ny, nu);
  out.discrete.ts = m.ts;
  out.fit = readVector(f.find("fit_percent"), json_file::Range::atMost(100));
  return out;
}

MotorFit readArmature(const json_file::Node& a) {
  a.onlyKeys({"resistance_ohm", "inductance_h", "back_emf", "dead_band", "dead_band_estimated",
              "residual_rms_v", "rows"});
  MotorFit out;
  out.resistance = a.get("resistance_ohm").number(json_file::Range::above(0));
  out.inductance = a.get("inductance_h").number(json_file::Range::atLeast(0));
  out.back_emf = a.get("back_emf").number(json_file::Range::above(0));
  out.dead_band = a.get("dead_band").number(json_file::Range::atLeast(0));
  out.dead_band_estimated = a.find("dead_band_estimated").boolean();
  out.residual_rms = a.find("residual_rms_v").number(json_file::Range::atLeast(0));
  out.rows = static_cast<Eigen::Index>(a.find("rows").integer(0, INT64_MAX));
  return out;
}

Expected<ModelFile> modelFromDocument(const Json& doc) {
  json_file::Problem problem;
  const json_file::Node root(doc, problem);
  json_file::formatVersion(root, kFormat, kVersion);
  root.onlyKeys({"format", "version", "method", "inputs", "outputs", "continuous", "Ts_s",
                 "discrete", "fit_percent", "dataset", "notes", "input_offset", "friction",
                 "armature"});
  ModelFile m;
  m.ts = root.get("Ts_s").number(json_file::Range{0, 3600, true});
  const json_file::Node ct = root.get("continuous");
  ct.onlyKeys({"A", "B", "C", "D"});
  const Eigen::MatrixXd a = readMatrix(ct.get("A"), -1, -1);
  const auto n = static_cast<int>(a.rows());
  if (problem.ok() && (n < 1 || a.cols() != n)) ct.get("A").fail("must be square and non-empty");
  m.continuous.A = a;
  m.continuous.B = readMatrix(ct.get("B"), n, -1);
  m.continuous.C = readMatrix(ct.get("C"), -1, n);
  m.continuous.D = readMatrix(ct.get("D"), static_cast<int>(m.continuous.C.rows()),
                              static_cast<int>(m.continuous.B.cols()));
  m.continuous.ts = 0;
  const auto ny = static_cast<int>(m.continuous.C.rows());
  if (const json_file::Node dt = root.find("discrete"); !dt.absent()) {
    dt.onlyKeys({"A", "B", "C", "D", "K", "x0"});  // A..D follow from continuous and Ts
    if (const json_file::Node k = dt.find("K"); !k.absent()) {
      m.K = readMatrix(k, -1, -1);
      if (problem.ok() && m.K.size() > 0 && (m.K.rows() != n || m.K.cols() != ny)) {
        k.fail("must be nx x ny (" + std::to_string(n) + " x " + std::to_string(ny) + ")");
      }
    }
    m.x0 = readVector(dt.find("x0"));
    if (problem.ok() && m.x0.size() != 0 && m.x0.size() != n) {
      dt.get("x0").fail("must have nx = " + std::to_string(n) + " entries");
    }
  }
  m.input_offset = readVector(root.find("input_offset"));
  if (problem.ok() && m.input_offset.size() != 0 && m.input_offset.size() != m.continuous.B.cols()) {
    root.get("input_offset").fail("must have nu = " + std::to_string(m.continuous.B.cols()) + " entries");
  }
  if (const json_file::Node fit = root.find("fit_percent"); !fit.absent()) {
    fit.onlyKeys({"estimation", "validation"});
    m.fit_estimation = readVector(fit.find("estimation"), json_file::Range::atMost(100));
    m.fit_validation = readVector(fit.find("validation"), json_file::Range::atMost(100));
  }
  m.inputs = readChannels(root.find("inputs"));
  m.outputs = readChannels(root.find("outputs"));
  m.method = root.find("method").string();
  if (const json_file::Node prov = root.find("dataset"); !prov.absent()) {
    for (const std::string& key : prov.keys()) m.dataset.emplace_back(key, prov.get(key).string());
  }
  if (const json_file::Node notes = root.find("notes"); !notes.absent()) {
    for (std::size_t i = 0; i < notes.size(); ++i) m.notes.push_back(notes.at(i).string());
  }
  if (const json_file::Node fr = root.find("friction"); !fr.absent() && problem.ok())
    m.friction = readFriction(fr, m);
  if (const json_file::Node arm = root.find("armature"); !arm.absent()) m.armature = readArmature(arm);
  if (!problem.ok()) return makeError(ErrorCode::kParse, problem.message);
  if (Status s = model::validate(m.continuous); !s.ok()) return makeError(s.code, s.message);
  return m;
}

}  // namespace

Expected<std::string> modelToJson(const ModelFile& m) {
  const auto doc = modelToDocument(m);
  if (!doc.ok()) return doc.error();
  return json_file::dump(doc.value());
}

Expected<ModelFile> modelFromJson(const std::string& text) {
  const auto doc = json_file::parse(text);
  if (!doc.ok()) return doc.error();
  return modelFromDocument(doc.value());
}

Error writeModelJson(const ModelFile& m, const std::string& path) {
  const auto doc = modelToDocument(m);
  if (!doc.ok()) return doc.error();
  if (Error e = json_file::writeFile(path, doc.value()); e.code != ErrorCode::kOk) {
    return makeError(e.code, path + ": " + e.message);
  }
  return {};
}

Expected<ModelFile> readModelJson(const std::string& path) {
  const auto doc = json_file::readFile(path);
  Expected<ModelFile> m = doc.ok() ? modelFromDocument(doc.value()) : Expected<ModelFile>(doc.error());
  if (!m.ok()) return makeError(m.error().code, path + ": " + m.error().message);
  return m;
}

Expected<std::string> exportOctave(const ModelFile& m) {
  if (Status s = model::validate(m.continuous); !s.ok())
    return makeError(s.code, std::string("export: ") + s.message);
  std::string s = "% MotorLab identified model";
  if (!m.method.empty()) s += " (" + m.method + ")";
  s +=
      "\n% continuous time: dx/dt = Ac x + Bc u, y = Cc x + Dc u; discrete form by ZOH at Ts [s]\n";
  s += "Ac = " + octMatrix(m.continuous.A) + ";\n";
  s += "Bc = " + octMatrix(m.continuous.B) + ";\n";
  s += "Cc = " + octMatrix(m.continuous.C) + ";\n";
  s += "Dc = " + octMatrix(m.continuous.D) + ";\n";
  s += "Ts = " + formatNumber(m.ts) + ";\n";
  s += "K = " +
       octMatrix(m.K.size() ? m.K : Eigen::MatrixXd::Zero(m.continuous.nx(), m.continuous.ny())) +
       ";  % discrete predictor gain\n";
  s +=
      "x0 = " +
      octMatrix(m.x0.size() ? Eigen::MatrixXd(m.x0) : Eigen::MatrixXd::Zero(m.continuous.nx(), 1)) +
      ";\n";
  auto names = [&](const std::vector<Channel>& cs, bool unit) {
    std::string out = "{";
    for (size_t i = 0; i < cs.size(); ++i)
      out += (i ? ", " : "") + quoted(unit ? cs[i].unit : cs[i].name, '\'');
    return out + "}";
  };
  s += "if exist('ss') == 2 || exist('ss') == 5 || exist('ss') == 3\n";
  s += "  sysc = ss(Ac, Bc, Cc, Dc);\n";
  if (m.inputs.size() == static_cast<size_t>(m.continuous.nu()))
    s += "  sysc.InputName = " + names(m.inputs, false) + ";\n";
  if (m.outputs.size() == static_cast<size_t>(m.continuous.ny()))
    s += "  sysc.OutputName = " + names(m.outputs, false) + ";\n";
  s += "  sysd = c2d(sysc, Ts, 'zoh');\nend\n";
  if (m.inputs.size() == static_cast<size_t>(m.continuous.nu()))
    s += "input_units = " + names(m.inputs, true) + ";\n";
  if (m.outputs.size() == static_cast<size_t>(m.continuous.ny()))
    s += "output_units = " + names(m.outputs, true) + ";\n";
  return s;
}

Expected<std::string> exportCHeader(const ModelFile& m, const std::string& prefix) {
  if (prefix.empty() ||
      !(std::isalpha(static_cast<unsigned char>(prefix[0])) || prefix[0] == '_')) {
    return makeError(ErrorCode::kInvalidArgument,
                     "export: prefix '" + prefix + "' is not a C identifier");
  }
  for (char c : prefix) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_'))
      return makeError(ErrorCode::kInvalidArgument,
                       "export: prefix '" + prefix + "' is not a C identifier");
  }
  Expected<model::StateSpaceXd> d = m.discrete();
  if (!d.ok()) return d.error();
  std::string up = prefix;
  for (char& c : up) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  std::string s =
      "/* MotorLab identified model, discrete by ZOH: x(k+1) = A x + B u, y = C x + D u.\n";
  if (!m.method.empty()) s += " * " + m.method + "\n";
  s += " * Matrices are row-major. Generated; do not edit. */\n#ifndef " + up + "_H\n#define " +
       up + "_H\n\n";
  s += "#define " + up + "_NX " + std::to_string(d->nx()) + "\n#define " + up + "_NU " +
       std::to_string(d->nu()) + "\n#define " + up + "_NY " + std::to_string(d->ny()) + "\n";
  s += "static const double " + prefix + "_ts = " + formatNumber(m.ts) + "; /* [s] */\n";
  s += cArray(prefix + "_A", d->A) + cArray(prefix + "_B", d->B) + cArray(prefix + "_C", d->C) +
       cArray(prefix + "_D", d->D);
  s += cArray(prefix + "_K", m.K.size() ? m.K : Eigen::MatrixXd::Zero(d->nx(), d->ny()));
  s += "\n#endif\n";
  return s;
}

}  // namespace motorlab::ident
