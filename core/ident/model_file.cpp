#include "core/ident/model_file.hpp"

#include <cctype>
#include <fstream>
#include <sstream>

#include "core/common/json/json.hpp"

namespace motorlab::ident {
namespace {

json::Value matrixJson(const Eigen::MatrixXd& m) {
  json::Value rows = json::Value::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    std::vector<double> row(static_cast<size_t>(m.cols()));
    for (Eigen::Index c = 0; c < m.cols(); ++c) row[static_cast<size_t>(c)] = m(r, c);
    rows.push(json::Value::numbers(row));
  }
  return rows;
}

json::Value vectorJson(const Eigen::VectorXd& v) {
  return json::Value::numbers(std::vector<double>(v.data(), v.data() + v.size()));
}

json::Value channelsJson(const std::vector<Channel>& cs) {
  json::Value a = json::Value::array();
  for (const auto& c : cs) {
    json::Value o = json::Value::object();
    o.set("name", c.name);
    o.set("unit", c.unit);
    a.push(std::move(o));
  }
  return a;
}

Error jsonError(const json::Error& e) {
  return makeError(ErrorCode::kParse, "model file: " + e.toString());
}

// Matrix at `path`; rows x cols checked (cols < 0: any). An empty matrix is [] (0 rows).
Error readMatrix(const json::Node& root, const char* path, Eigen::Index rows, Eigen::Index cols,
                 Eigen::MatrixXd& out) {
  Expected<json::Node> n = [&]() -> Expected<json::Node> {
    auto r = root.get(path);
    if (!r.ok()) return jsonError(r.error());
    return r.value();
  }();
  if (!n.ok()) return n.error();
  if (n->value().isArray() && n->value().size() == 0) {
    out.resize(0, cols < 0 ? 0 : cols);
    if (rows > 0)
      return makeError(ErrorCode::kDimensionMismatch,
                       std::string("model file: ") + path + " is empty");
    return {};
  }
  auto m = n->matrix();
  if (!m.ok()) return jsonError(m.error());
  const auto& v = m.value();
  out.resize(static_cast<Eigen::Index>(v.size()),
             v.empty() ? 0 : static_cast<Eigen::Index>(v[0].size()));
  for (size_t r = 0; r < v.size(); ++r) {
    for (size_t c = 0; c < v[r].size(); ++c)
      out(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = v[r][c];
  }
  if ((rows >= 0 && out.rows() != rows) || (cols >= 0 && out.cols() != cols)) {
    return makeError(ErrorCode::kDimensionMismatch,
                     std::string("model file: ") + path + " must be " + std::to_string(rows) +
                         " x " + std::to_string(cols) + ", is " + std::to_string(out.rows()) +
                         " x " + std::to_string(out.cols()));
  }
  return {};
}

Error readVector(const json::Node& root, const char* path, Eigen::VectorXd& out) {
  if (!root.has(path)) {
    out.resize(0);
    return {};
  }
  auto n = root.get(path);
  if (!n.ok()) return jsonError(n.error());
  auto v = n->numbers();
  if (!v.ok()) return jsonError(v.error());
  out = Eigen::Map<const Eigen::VectorXd>(v->data(), static_cast<Eigen::Index>(v->size()));
  return {};
}

Error readChannels(const json::Node& root, const char* path, std::vector<Channel>& out) {
  out.clear();
  if (!root.has(path)) return {};
  auto n = root.get(path);
  if (!n.ok()) return jsonError(n.error());
  for (size_t i = 0; i < n->value().size(); ++i) {
    auto c = n->at(i);
    if (!c.ok()) return jsonError(c.error());
    auto name = c->string("name");
    auto unit = c->string("unit");
    if (!name.ok()) return jsonError(name.error());
    if (!unit.ok()) return jsonError(unit.error());
    out.push_back({name.value(), unit.value()});
  }
  return {};
}

std::string octMatrix(const Eigen::MatrixXd& m) {
  std::string s = "[";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    for (Eigen::Index c = 0; c < m.cols(); ++c) s += (c ? ", " : "") + json::formatNumber(m(r, c));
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
    for (Eigen::Index c = 0; c < m.cols(); ++c) s += " " + json::formatNumber(m(r, c)) + ",";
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

Expected<std::string> modelToJson(const ModelFile& m) {
  if (Status s = model::validate(m.continuous); !s.ok())
    return makeError(s.code, std::string("model file: ") + s.message);
  Expected<model::StateSpaceXd> d = m.discrete();
  if (!d.ok()) return d.error();
  json::Value root = json::Value::object();
  root.set("format", "motorlab-model");
  root.set("version", 1);
  root.set("method", m.method);
  root.set("inputs", channelsJson(m.inputs));
  root.set("outputs", channelsJson(m.outputs));
  json::Value ct = json::Value::object();
  ct.set("A", matrixJson(m.continuous.A));
  ct.set("B", matrixJson(m.continuous.B));
  ct.set("C", matrixJson(m.continuous.C));
  ct.set("D", matrixJson(m.continuous.D));
  root.set("continuous", std::move(ct));
  root.set("Ts_s", m.ts);
  if (m.input_offset.size() > 0) root.set("input_offset", vectorJson(m.input_offset));
  json::Value dt = json::Value::object();
  dt.set("A", matrixJson(d->A));
  dt.set("B", matrixJson(d->B));
  dt.set("C", matrixJson(d->C));
  dt.set("D", matrixJson(d->D));
  dt.set("K", matrixJson(m.K));
  dt.set("x0", vectorJson(m.x0));
  root.set("discrete", std::move(dt));
  json::Value fit = json::Value::object();
  fit.set("estimation", vectorJson(m.fit_estimation));
  fit.set("validation", vectorJson(m.fit_validation));
  root.set("fit_percent", std::move(fit));
  json::Value prov = json::Value::object();
  for (const auto& kv : m.dataset) prov.set(kv.first, kv.second);
  root.set("dataset", std::move(prov));
  auto text = json::write(root);
  if (!text.ok()) return jsonError(text.error());
  return text.value();
}

Expected<ModelFile> modelFromJson(const std::string& text) {
  auto doc = json::parse(text);
  if (!doc.ok()) return jsonError(doc.error());
  const json::Node root(doc.value());
  auto fmt = root.string("format");
  if (!fmt.ok()) return jsonError(fmt.error());
  if (fmt.value() != "motorlab-model")
    return makeError(ErrorCode::kParse,
                     "model file: format is '" + fmt.value() + "', expected 'motorlab-model'");
  ModelFile m;
  auto ts = root.number("Ts_s");
  if (!ts.ok()) return jsonError(ts.error());
  m.ts = ts.value();
  if (!(m.ts > 0)) return makeError(ErrorCode::kInvalidArgument, "model file: Ts_s must be > 0");
  Eigen::MatrixXd a, b, c, dd;
  if (Error e = readMatrix(root, "continuous.A", -1, -1, a); e.code != ErrorCode::kOk) return e;
  const Eigen::Index n = a.rows();
  if (n < 1 || a.cols() != n)
    return makeError(ErrorCode::kDimensionMismatch,
                     "model file: continuous.A must be square and non-empty");
  if (Error e = readMatrix(root, "continuous.B", n, -1, b); e.code != ErrorCode::kOk) return e;
  if (Error e = readMatrix(root, "continuous.C", -1, n, c); e.code != ErrorCode::kOk) return e;
  if (Error e = readMatrix(root, "continuous.D", c.rows(), b.cols(), dd); e.code != ErrorCode::kOk)
    return e;
  m.continuous.A = a;
  m.continuous.B = b;
  m.continuous.C = c;
  m.continuous.D = dd;
  m.continuous.ts = 0;
  if (root.has("discrete.K")) {
    Eigen::MatrixXd k;
    if (Error e = readMatrix(root, "discrete.K", -1, -1, k); e.code != ErrorCode::kOk) return e;
    if (k.size() > 0 && (k.rows() != n || k.cols() != c.rows()))
      return makeError(ErrorCode::kDimensionMismatch, "model file: discrete.K must be nx x ny");
    m.K = k;
  }
  if (Error e = readVector(root, "discrete.x0", m.x0); e.code != ErrorCode::kOk) return e;
  if (m.x0.size() != 0 && m.x0.size() != n)
    return makeError(ErrorCode::kDimensionMismatch, "model file: discrete.x0 must have nx entries");
  if (Error e = readVector(root, "input_offset", m.input_offset); e.code != ErrorCode::kOk) return e;
  if (m.input_offset.size() != 0 && m.input_offset.size() != b.cols())
    return makeError(ErrorCode::kDimensionMismatch, "model file: input_offset must have nu entries");
  if (Error e = readVector(root, "fit_percent.estimation", m.fit_estimation);
      e.code != ErrorCode::kOk)
    return e;
  if (Error e = readVector(root, "fit_percent.validation", m.fit_validation);
      e.code != ErrorCode::kOk)
    return e;
  if (Error e = readChannels(root, "inputs", m.inputs); e.code != ErrorCode::kOk) return e;
  if (Error e = readChannels(root, "outputs", m.outputs); e.code != ErrorCode::kOk) return e;
  if (root.has("method")) {
    auto s = root.string("method");
    if (!s.ok()) return jsonError(s.error());
    m.method = s.value();
  }
  if (const json::Value* prov = doc.value().find("dataset"); prov != nullptr && prov->isObject()) {
    for (const auto& mem : prov->asObject())
      m.dataset.emplace_back(mem.key, mem.value.isString() ? mem.value.asString() : std::string());
  }
  if (Status s = model::validate(m.continuous); !s.ok())
    return makeError(s.code, std::string("model file: ") + s.message);
  return m;
}

Error writeModelJson(const ModelFile& m, const std::string& path) {
  Expected<std::string> text = modelToJson(m);
  if (!text.ok()) return text.error();
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return makeError(ErrorCode::kIo, "cannot open '" + path + "' for writing");
  out << text.value();
  out.flush();
  if (!out) return makeError(ErrorCode::kIo, "write to '" + path + "' failed");
  return {};
}

Expected<ModelFile> readModelJson(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(ErrorCode::kIo, "cannot open '" + path + "' for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  Expected<ModelFile> m = modelFromJson(ss.str());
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
  s += "Ts = " + json::formatNumber(m.ts) + ";\n";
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
  s += "static const double " + prefix + "_ts = " + json::formatNumber(m.ts) + "; /* [s] */\n";
  s += cArray(prefix + "_A", d->A) + cArray(prefix + "_B", d->B) + cArray(prefix + "_C", d->C) +
       cArray(prefix + "_D", d->D);
  s += cArray(prefix + "_K", m.K.size() ? m.K : Eigen::MatrixXd::Zero(d->nx(), d->ny()));
  s += "\n#endif\n";
  return s;
}

}  // namespace motorlab::ident
