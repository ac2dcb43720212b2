#include "core/ident/dataset.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace motorlab::ident {
namespace {

std::string trim(std::string_view s) {
  size_t b = 0;
  size_t e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return std::string(s.substr(b, e - b));
}

std::vector<std::string> splitComma(std::string_view line) {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      break;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
  return out;
}

std::string num(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

// For messages: 9 significant digits hide the rounding of differences like 0.35 - 0.2.
std::string shortNum(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string at(size_t line, size_t col, const std::string& name) {
  return "line " + std::to_string(line) + ", column " + std::to_string(col) + " ('" + name + "')";
}

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return s;
}

}  // namespace

const std::string* Dataset::meta(const std::string& key) const {
  for (const auto& kv : metadata) {
    if (kv.first == key) return &kv.second;
  }
  return nullptr;
}

void Dataset::setMeta(const std::string& key, const std::string& value) {
  for (auto& kv : metadata) {
    if (kv.first == key) {
      kv.second = value;
      return;
    }
  }
  metadata.emplace_back(key, value);
}

Error validateDataset(const Dataset& d) {
  const Eigen::Index n = d.size();
  if (n < 2)
    return makeError(ErrorCode::kInvalidArgument,
                     "dataset: too few samples (" + std::to_string(n) + ")");
  if (d.u.cols() != n || d.y.cols() != n) {
    return makeError(
        ErrorCode::kDimensionMismatch,
        "dataset: u and y must have one column per time sample (" + std::to_string(n) + ")");
  }
  if (d.nu() < 1 || d.ny() < 1)
    return makeError(ErrorCode::kDimensionMismatch,
                     "dataset: needs at least one input and one output");
  if (static_cast<int>(d.inputs.size()) != d.nu() || static_cast<int>(d.outputs.size()) != d.ny()) {
    return makeError(ErrorCode::kDimensionMismatch,
                     "dataset: one Channel (name, unit) per input and output row");
  }
  if (!(d.ts > 0.0) || !std::isfinite(d.ts))
    return makeError(ErrorCode::kInvalidArgument, "dataset: Ts must be finite and > 0");
  for (int i = 0; i < d.nu(); ++i) {
    if (!d.u.row(i).allFinite())
      return makeError(ErrorCode::kNotFinite,
                       "dataset: input '" + d.inputs[i].name + "' has a NaN or inf sample");
  }
  for (int i = 0; i < d.ny(); ++i) {
    if (!d.y.row(i).allFinite())
      return makeError(ErrorCode::kNotFinite,
                       "dataset: output '" + d.outputs[i].name + "' has a NaN or inf sample");
  }
  if (!d.time.allFinite())
    return makeError(ErrorCode::kNotFinite, "dataset: time has a NaN or inf sample");
  return {};
}

Eigen::Index minSamplesFor(int nu, int ny, int order, int horizon) {
  // j = N - 2i + 1 >= 2i(nu + ny) + order
  return static_cast<Eigen::Index>(2 * horizon * (nu + ny) + order + 2 * horizon - 1);
}

Error checkSamplesFor(const Dataset& d, int order, int horizon) {
  if (horizon < 1 || order < 1 || order > horizon * d.ny()) {
    return makeError(ErrorCode::kInvalidArgument, "subspace: order " + std::to_string(order) +
                                                      " needs horizon >= order / ny (horizon is " +
                                                      std::to_string(horizon) + ")");
  }
  const Eigen::Index need = minSamplesFor(d.nu(), d.ny(), order, horizon);
  if (d.size() < need) {
    return makeError(ErrorCode::kInvalidArgument,
                     "too few samples: N = " + std::to_string(d.size()) + ", order " +
                         std::to_string(order) + " with horizon " + std::to_string(horizon) +
                         " needs at least " + std::to_string(need));
  }
  return {};
}

Expected<CsvTable> parseCsvTable(const std::string& text) {
  CsvTable t;
  size_t line_no = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    const std::string_view raw(text.data() + pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    const std::string line = trim(raw);
    if (line.empty()) continue;
    if (line[0] == '#') {
      if (!t.columns.empty()) continue;  // comments after the header row are ignored
      const std::string body = trim(std::string_view(line).substr(1));
      const size_t colon = body.find(':');
      if (colon == std::string::npos) continue;  // a free comment
      t.keys.push_back({trim(std::string_view(body).substr(0, colon)),
                        trim(std::string_view(body).substr(colon + 1)), line_no});
      continue;
    }
    if (t.columns.empty()) {
      t.columns = splitComma(line);
      t.headerLine = line_no;
      bool allNumbers = true;
      for (size_t c = 0; c < t.columns.size(); ++c) {
        const std::string& name = t.columns[c];
        if (name.empty())
          return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) + ", column " +
                                                  std::to_string(c + 1) + ": empty column name");
        double v = 0;
        const auto r = std::from_chars(name.data(), name.data() + name.size(), v);
        allNumbers = allNumbers && r.ec == std::errc() && r.ptr == name.data() + name.size();
      }
      if (allNumbers) {
        return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) +
                                                ": numbers where the column-name row belongs "
                                                "(name the columns, e.g. time_s,position_m)");
      }
      t.values.assign(t.columns.size(), {});
      continue;
    }
    const std::vector<std::string> cells = splitComma(line);
    if (cells.size() != t.columns.size()) {
      return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) + ": expected " +
                                              std::to_string(t.columns.size()) + " columns, found " +
                                              std::to_string(cells.size()));
    }
    for (size_t c = 0; c < cells.size(); ++c) {
      const std::string& cell = cells[c];
      double v = 0;
      const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
      if (cell.empty() || r.ec != std::errc() || r.ptr != cell.data() + cell.size()) {
        if (r.ec == std::errc::result_out_of_range) {
          return makeError(ErrorCode::kNotFinite,
                           at(line_no, c + 1, t.columns[c]) + ": '" + cell + "' is out of range");
        }
        return makeError(ErrorCode::kParse,
                         at(line_no, c + 1, t.columns[c]) + ": '" + cell + "' is not a number");
      }
      if (!std::isfinite(v)) {
        return makeError(ErrorCode::kNotFinite, at(line_no, c + 1, t.columns[c]) +
                                                    ": NaN or inf ('" + cell + "') is not allowed");
      }
      t.values[c].push_back(v);
    }
    t.rowLines.push_back(line_no);
  }
  if (t.columns.empty()) return makeError(ErrorCode::kParse, "no column-name row found");
  return t;
}

Expected<CsvTable> readCsvTable(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(ErrorCode::kIo, "cannot open '" + path + "' for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  Expected<CsvTable> r = parseCsvTable(ss.str());
  if (!r.ok()) return makeError(r.error().code, path + ": " + r.error().message);
  return r;
}

Expected<Dataset> parseCsv(const std::string& text, const CsvOptions& options) {
  Expected<CsvTable> table = parseCsvTable(text);
  if (!table.ok()) return table.error();
  Dataset d;
  std::vector<std::string> units;
  std::vector<std::string> roles;
  std::optional<double> header_ts;
  for (const CsvTable::Key& k : table->keys) {
    if (k.key == "Ts" || k.key == "ts" || k.key == "Ts_s") {
      double v = 0;
      const std::string& value = k.value;
      const auto r = std::from_chars(value.data(), value.data() + value.size(), v);
      if (r.ec != std::errc() || r.ptr != value.data() + value.size() || !(v > 0) ||
          !std::isfinite(v)) {
        return makeError(ErrorCode::kParse, "line " + std::to_string(k.line) + ": Ts '" + value +
                                                "' is not a positive number");
      }
      header_ts = v;
    } else if (k.key == "units") {
      units = splitComma(k.value);
    } else if (k.key == "roles") {
      roles = splitComma(k.value);
    } else {
      d.metadata.emplace_back(k.key, k.value);
    }
  }
  const std::vector<std::string>& header = table->columns;
  const size_t header_line = table->headerLine;
  const std::vector<std::vector<double>>& cols = table->values;
  const std::vector<size_t>& row_line = table->rowLines;  // source line of each data row
  if (!units.empty() && units.size() != header.size()) {
    return makeError(ErrorCode::kParse, "'# units:' lists " + std::to_string(units.size()) +
                                            " units for " + std::to_string(header.size()) +
                                            " columns");
  }
  if (!roles.empty() && roles.size() != header.size()) {
    return makeError(ErrorCode::kParse, "'# roles:' lists " + std::to_string(roles.size()) +
                                            " roles for " + std::to_string(header.size()) +
                                            " columns");
  }

  // Resolve columns.
  auto find = [&](const std::string& name) -> int {
    for (size_t c = 0; c < header.size(); ++c) {
      if (header[c] == name) return static_cast<int>(c);
    }
    return -1;
  };
  int time_col = -1;
  std::vector<int> in_cols;
  std::vector<int> out_cols;
  const bool explicit_io = !options.input_columns.empty() || !options.output_columns.empty();
  if (explicit_io) {
    for (const auto& name : options.input_columns) {
      const int c = find(name);
      if (c < 0)
        return makeError(ErrorCode::kInvalidArgument,
                         "missing column: input '" + name + "' not in the header (line " +
                             std::to_string(header_line) + ": " + joined(header) + ")");
      in_cols.push_back(c);
    }
    for (const auto& name : options.output_columns) {
      const int c = find(name);
      if (c < 0)
        return makeError(ErrorCode::kInvalidArgument,
                         "missing column: output '" + name + "' not in the header (line " +
                             std::to_string(header_line) + ": " + joined(header) + ")");
      out_cols.push_back(c);
    }
  } else if (!roles.empty()) {
    for (size_t c = 0; c < roles.size(); ++c) {
      if (roles[c] == "time")
        time_col = static_cast<int>(c);
      else if (roles[c] == "input")
        in_cols.push_back(static_cast<int>(c));
      else if (roles[c] == "output")
        out_cols.push_back(static_cast<int>(c));
      else if (roles[c] != "ignore")
        return makeError(ErrorCode::kParse, "'# roles:' column " + std::to_string(c + 1) +
                                                ": unknown role '" + roles[c] +
                                                "' (time, input, output, ignore)");
    }
  } else if (header.size() >= 3) {
    time_col = 0;
    for (size_t c = 1; c + 1 < header.size(); ++c) in_cols.push_back(static_cast<int>(c));
    out_cols.push_back(static_cast<int>(header.size() - 1));
  }
  if (!options.time_column.empty()) {
    time_col = find(options.time_column);
    if (time_col < 0)
      return makeError(ErrorCode::kInvalidArgument, "missing column: time '" + options.time_column +
                                                        "' not in the header (line " +
                                                        std::to_string(header_line) + ": " +
                                                        joined(header) + ")");
  } else if (time_col < 0 && explicit_io) {
    time_col = 0;
    if (std::find(in_cols.begin(), in_cols.end(), 0) != in_cols.end() ||
        std::find(out_cols.begin(), out_cols.end(), 0) != out_cols.end()) {
      return makeError(ErrorCode::kInvalidArgument,
                       "no time column: name it in CsvOptions::time_column");
    }
  }
  if (time_col < 0)
    return makeError(ErrorCode::kInvalidArgument,
                     "no time column (give '# roles:' or CsvOptions::time_column)");
  if (in_cols.empty()) return makeError(ErrorCode::kInvalidArgument, "no input column selected");
  if (out_cols.empty()) return makeError(ErrorCode::kInvalidArgument, "no output column selected");

  const size_t n = cols[0].size();
  if (n < 2)
    return makeError(ErrorCode::kInvalidArgument,
                     "too few samples: " + std::to_string(n) + " data rows, need at least 2");

  d.time = Eigen::Map<const Eigen::VectorXd>(cols[time_col].data(), static_cast<Eigen::Index>(n));
  // Time: strictly increasing and uniform.
  for (size_t k = 1; k < n; ++k) {
    if (!(d.time[k] > d.time[k - 1])) {
      return makeError(ErrorCode::kInvalidArgument,
                       at(row_line[k], time_col + 1, header[time_col]) + ": time " +
                           shortNum(d.time[k]) + " s is not after the previous " +
                           shortNum(d.time[k - 1]) + " s (non-increasing time)");
    }
  }
  const double ts =
      header_ts ? *header_ts : (d.time[n - 1] - d.time[0]) / static_cast<double>(n - 1);
  for (size_t k = 1; k < n; ++k) {
    const double dt = d.time[k] - d.time[k - 1];
    if (std::abs(dt - ts) > options.time_tolerance * ts) {
      return makeError(ErrorCode::kInvalidArgument,
                       at(row_line[k], time_col + 1, header[time_col]) + ": time step " +
                           shortNum(dt) + " s differs from Ts = " + shortNum(ts) +
                           " s (non-uniform sampling)");
    }
  }
  d.ts = ts;
  auto unit = [&](int c) { return units.empty() ? std::string() : units[c]; };
  d.u.resize(static_cast<Eigen::Index>(in_cols.size()), static_cast<Eigen::Index>(n));
  d.y.resize(static_cast<Eigen::Index>(out_cols.size()), static_cast<Eigen::Index>(n));
  for (size_t i = 0; i < in_cols.size(); ++i) {
    d.u.row(static_cast<Eigen::Index>(i)) =
        Eigen::Map<const Eigen::RowVectorXd>(cols[in_cols[i]].data(), static_cast<Eigen::Index>(n));
    d.inputs.push_back({header[in_cols[i]], unit(in_cols[i])});
  }
  for (size_t i = 0; i < out_cols.size(); ++i) {
    d.y.row(static_cast<Eigen::Index>(i)) = Eigen::Map<const Eigen::RowVectorXd>(
        cols[out_cols[i]].data(), static_cast<Eigen::Index>(n));
    d.outputs.push_back({header[out_cols[i]], unit(out_cols[i])});
  }
  return d;
}

Expected<Dataset> readCsv(const std::string& path, const CsvOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return makeError(ErrorCode::kIo, "cannot open '" + path + "' for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  Expected<Dataset> r = parseCsv(ss.str(), options);
  if (!r.ok()) return makeError(r.error().code, path + ": " + r.error().message);
  return r;
}

std::string formatCsv(const Dataset& d) {
  std::string s = "# motorlab dataset\n# Ts: " + num(d.ts) + "\n";
  for (const auto& kv : d.metadata) s += "# " + kv.first + ": " + kv.second + "\n";
  s += "# units: s";
  for (const auto& c : d.inputs) s += ", " + c.unit;
  for (const auto& c : d.outputs) s += ", " + c.unit;
  s += "\n# roles: time";
  for (size_t i = 0; i < d.inputs.size(); ++i) s += ", input";
  for (size_t i = 0; i < d.outputs.size(); ++i) s += ", output";
  s += "\ntime";
  for (const auto& c : d.inputs) s += "," + c.name;
  for (const auto& c : d.outputs) s += "," + c.name;
  s += "\n";
  for (Eigen::Index k = 0; k < d.size(); ++k) {
    s += num(d.time[k]);
    for (Eigen::Index i = 0; i < d.u.rows(); ++i) s += "," + num(d.u(i, k));
    for (Eigen::Index i = 0; i < d.y.rows(); ++i) s += "," + num(d.y(i, k));
    s += "\n";
  }
  return s;
}

Error writeCsv(const Dataset& d, const std::string& path) {
  if (Error e = validateDataset(d); e.code != ErrorCode::kOk) return e;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return makeError(ErrorCode::kIo, "cannot open '" + path + "' for writing");
  out << formatCsv(d);
  out.flush();
  if (!out) return makeError(ErrorCode::kIo, "write to '" + path + "' failed");
  return {};
}

}  // namespace motorlab::ident
