#include "core/ident/dataset.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>

namespace motorlab::ident {
namespace {

std::string trim(std::string_view s) {
  size_t b = 0;
  size_t e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return std::string(s.substr(b, e - b));
}

std::vector<std::string> splitComma(std::string_view line, char delimiter = ',') {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(delimiter, start);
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

// A time unit: its seconds and the name the reader's note gives it.
struct TimeUnit {
  double seconds;
  const char* name;
};

// The time unit a '# units:' entry or a name's suffix spells, or null when it is not one.
const TimeUnit* timeUnitOf(const std::string& u) {
  static constexpr TimeUnit kSeconds{1.0, "s"}, kMs{1e-3, "ms"}, kUs{1e-6, "us"}, kNs{1e-9, "ns"},
      kMin{60.0, "min"}, kH{3600.0, "h"};
  if (u.empty() || u == "s" || u == "sec" || u == "secs" || u == "second" || u == "seconds" ||
      u == "1")
    return &kSeconds;
  if (u == "ms") return &kMs;
  if (u == "us" || u == "\xc2\xb5s" || u == "\xce\xbcs") return &kUs;  // us, micro sign, mu
  if (u == "ns") return &kNs;
  if (u == "min") return &kMin;
  if (u == "h") return &kH;
  return nullptr;
}

// The unit of a time column: from its '# units:' entry (null: a unit that is not a time unit),
// else from its name's suffix (t_ms, time [ms], time(us), t_ns); seconds when neither says.
// `from` names the source.
const TimeUnit* timeUnitOfColumn(const std::string& name, const std::string& unit,
                                 std::string& from) {
  if (!unit.empty()) {
    from = "its unit";
    return timeUnitOf(unit);
  }
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const char* u : {"ms", "us", "\xc2\xb5s", "\xce\xbcs", "ns"}) {
    const std::string unitName(u);
    for (const std::string& form :
         {"_" + unitName, "[" + unitName + "]", "(" + unitName + ")", " " + unitName}) {
      if (lower.size() > form.size() &&
          lower.compare(lower.size() - form.size(), form.size(), form) == 0) {
        from = "its name";
        return timeUnitOf(unitName);
      }
    }
  }
  return timeUnitOf("s");
}

// A cell as an error quotes it: a binary file's "cell" is kilobytes of raw bytes, so at most 40
// characters, each byte outside printable ASCII as '?'.
std::string quotedCell(std::string_view cell) {
  constexpr size_t kMax = 40;
  std::string out;
  for (size_t i = 0; i < cell.size() && i < kMax; ++i) {
    const auto c = static_cast<unsigned char>(cell[i]);
    out += c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?';
  }
  if (cell.size() > kMax) out += "...";
  return out;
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

namespace {

// The CSV reader, fed one line at a time (the whole text, or a file in chunks): the header
// block and the column-name row are parsed as they come, the columns chosen then, and each data
// row parses only the chosen cells straight into the sample-major storage of u, y and time.
// In table mode it keeps the header block as written and every column (CsvTable).
class CsvReader {
 public:
  explicit CsvReader(const CsvOptions& options, size_t size_hint)
      : opt_(options), hint_(size_hint) {}
  struct TableMode {};
  explicit CsvReader(TableMode) : opt_(kNoOptions), hint_(0), table_(CsvTable{}) {}

  Error line(std::string_view raw, size_t line_no) {
    // A spreadsheet's UTF-8 byte order mark would become part of the first column's name.
    if (line_no == 1 && raw.substr(0, 3) == "\xEF\xBB\xBF") raw.remove_prefix(3);
    std::string_view line = trimView(raw);
    if (line.empty()) return skipped(line_no);
    if (line[0] == '#') {
      if (!header_.empty()) return skipped(line_no);  // comments after the header are ignored
      return headerLine(line, line_no);
    }
    if (header_.empty()) return columnNames(line, line_no);
    return dataRow(line, line_no);
  }

  Expected<Dataset> finish() {
    if (header_.empty()) return makeError(ErrorCode::kParse, "no column-name row found");
    const size_t n = rows_;
    if (n < 2)
      return makeError(ErrorCode::kInvalidArgument,
                       "too few samples: " + std::to_string(n) + " data rows, need at least 2");
    d_.time = Eigen::Map<const Eigen::VectorXd>(time_.data(), static_cast<Eigen::Index>(n));
    std::vector<double>().swap(time_);
    const std::string& tname = header_[static_cast<size_t>(time_col_)];
    std::string unitFrom;
    const std::string timeUnit =
        units_.empty() ? std::string() : units_[static_cast<size_t>(time_col_)];
    const TimeUnit* timeIn = timeUnitOfColumn(tname, timeUnit, unitFrom);
    // A unit that is no time unit would give a model in the wrong time scale without a word.
    if (timeIn == nullptr)
      return makeError(ErrorCode::kInvalidArgument,
                       "time column '" + tname + "': its unit '" + timeUnit +
                           "' is not a time unit (s, ms, us, ns, min or h)");
    if (timeIn->seconds != 1.0) {
      d_.time *= timeIn->seconds;
      d_.reading_notes.push_back("time '" + tname + "' read in " + timeIn->name + " (" + unitFrom +
                                 ")");
    }
    for (size_t k = 1; k < n; ++k) {
      if (!(d_.time[k] > d_.time[k - 1])) {
        return makeError(ErrorCode::kInvalidArgument,
                         at(lineOf(k), time_col_ + 1, tname) + ": time " + shortNum(d_.time[k]) +
                             " s is not after the previous " + shortNum(d_.time[k - 1]) +
                             " s (non-increasing time)");
      }
    }
    double ts =
        header_ts_ ? *header_ts_ : (d_.time[n - 1] - d_.time[0]) / static_cast<double>(n - 1);
    for (size_t k = 1; k < n; ++k) {
      const double dt = d_.time[k] - d_.time[k - 1];
      if (std::abs(dt - ts) > opt_.time_tolerance * ts) {
        const std::optional<double> uniform = jitteredGrid(n);
        if (uniform) {
          ts = *uniform;
          break;
        }
        return makeError(ErrorCode::kInvalidArgument,
                         at(lineOf(k), time_col_ + 1, tname) + ": time step " + shortNum(dt) +
                             " s differs from Ts = " + shortNum(ts) + " s (non-uniform sampling)");
      }
    }
    d_.ts = ts;
    const auto nu = static_cast<Eigen::Index>(in_cols_.size());
    const auto ny = static_cast<Eigen::Index>(out_cols_.size());
    d_.u = Eigen::Map<const Eigen::MatrixXd>(u_.data(), nu, static_cast<Eigen::Index>(n));
    std::vector<double>().swap(u_);
    d_.y = Eigen::Map<const Eigen::MatrixXd>(y_.data(), ny, static_cast<Eigen::Index>(n));
    std::vector<double>().swap(y_);
    const auto unit = [&](int c) {
      return units_.empty() ? std::string() : units_[static_cast<size_t>(c)];
    };
    for (int c : in_cols_) d_.inputs.push_back({header_[static_cast<size_t>(c)], unit(c)});
    for (int c : out_cols_) d_.outputs.push_back({header_[static_cast<size_t>(c)], unit(c)});
    return std::move(d_);
  }

  // Timestamps a logger took with jitter: the samples are uniform when every stamp lies within
  // a quarter period of one grid t0 + k Ts (no sample missing or doubled), Ts the header's or the
  // least-squares slope. Returns that Ts and notes the largest deviation; nullopt otherwise.
  std::optional<double> jitteredGrid(size_t n) {
    const double kMid = 0.5 * static_cast<double>(n - 1);
    double ts = 0;
    if (header_ts_) {
      ts = *header_ts_;
    } else {
      double num = 0, den = 0;
      for (size_t k = 0; k < n; ++k) {
        const double dk = static_cast<double>(k) - kMid;
        num += dk * (d_.time[static_cast<Eigen::Index>(k)] - d_.time[0]);
        den += dk * dk;
      }
      ts = num / den;
    }
    if (!(ts > 0)) return std::nullopt;
    double offset = 0;
    for (size_t k = 0; k < n; ++k)
      offset += d_.time[static_cast<Eigen::Index>(k)] - d_.time[0] - static_cast<double>(k) * ts;
    offset /= static_cast<double>(n);
    double worst = 0;
    for (size_t k = 0; k < n; ++k) {
      const double e =
          d_.time[static_cast<Eigen::Index>(k)] - d_.time[0] - static_cast<double>(k) * ts - offset;
      worst = std::max(worst, std::abs(e));
    }
    if (worst > 0.25 * ts) return std::nullopt;
    char buf[160];
    std::snprintf(buf, sizeof(buf),
                  "timestamps jitter by up to %.3g %% of Ts about a uniform grid: taken as uniform "
                  "at Ts = %.9g s",
                  100.0 * worst / ts, ts);
    d_.reading_notes.emplace_back(buf);
    return ts;
  }

  Expected<CsvTable> finishTable() {
    if (header_.empty()) return makeError(ErrorCode::kParse, "no column-name row found");
    return std::move(*table_);
  }

 private:
  static inline const CsvOptions kNoOptions{};

  static std::string_view trimView(std::string_view s) {
    size_t b = 0, e = s.size();
    while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
    while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
    return s.substr(b, e - b);
  }

  // A line that is not a data row after the column names: later rows' line numbers shift.
  Error skipped(size_t line_no) {
    if (!header_.empty()) marks_.push_back({rows_, line_no + 1});
    return {};
  }
  size_t lineOf(size_t row) const {
    // The last mark at or before the row: rows after it follow line by line.
    auto it = std::upper_bound(marks_.begin(), marks_.end(), row,
                               [](size_t r, const Mark& m) { return r < m.row; });
    --it;  // marks_[0] is the first data row
    return it->line + (row - it->row);
  }

  Error headerLine(std::string_view line, size_t line_no) {
    const std::string body = trim(line.substr(1));
    const size_t colon = body.find(':');
    if (colon == std::string::npos) return {};  // a free comment
    const std::string key = trim(std::string_view(body).substr(0, colon));
    const std::string value = trim(std::string_view(body).substr(colon + 1));
    if (table_) {
      table_->keys.push_back({key, value, line_no});
    } else if (key == "Ts" || key == "ts" || key == "Ts_s") {
      double v = 0;
      const auto r = std::from_chars(value.data(), value.data() + value.size(), v);
      if (r.ec != std::errc() || r.ptr != value.data() + value.size() || !(v > 0) ||
          !std::isfinite(v)) {
        return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) + ": Ts '" + value +
                                                "' is not a positive number");
      }
      header_ts_ = v;
    } else if (key == "units") {
      units_ = splitComma(value);
    } else if (key == "roles") {
      roles_ = splitComma(value);
    } else {
      d_.metadata.emplace_back(key, value);
    }
    return {};
  }

  Error columnNames(std::string_view line, size_t line_no) {
    // Commas, or what a spreadsheet in another locale writes: semicolons or tabs.
    if (line.find(',') == std::string_view::npos) {
      if (line.find(';') != std::string_view::npos)
        delimiter_ = ';';
      else if (line.find('\t') != std::string_view::npos)
        delimiter_ = '\t';
    }
    header_ = splitComma(line, delimiter_);
    for (std::string& name : header_) {  // "time" as a spreadsheet quotes it
      if (name.size() >= 2 && name.front() == '"' && name.back() == '"')
        name = trim(std::string_view(name).substr(1, name.size() - 2));
    }
    for (size_t c = 0; c < header_.size(); ++c) {
      if (header_[c].empty())
        return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) + ", column " +
                                                std::to_string(c + 1) + ": empty column name");
    }
    const bool allNumbers = std::all_of(header_.begin(), header_.end(), [](const std::string& n) {
      double v = 0;
      const auto r = std::from_chars(n.data(), n.data() + n.size(), v);
      return r.ec == std::errc() && r.ptr == n.data() + n.size();
    });
    if (allNumbers) {
      return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) +
                                              ": numbers where the column-name row belongs "
                                              "(name the columns, e.g. time_s,position_m)");
    }
    if (table_) {
      table_->columns = header_;
      table_->headerLine = line_no;
      table_->values.assign(header_.size(), {});
      dest_.resize(header_.size());
      for (size_t c = 0; c < header_.size(); ++c) dest_[c] = static_cast<int>(c);
      cells_.resize(header_.size());
      return {};
    }
    marks_.push_back({0, line_no + 1});
    if (Error e = resolve(line_no); e.code != ErrorCode::kOk) return e;
    // Room for the rows the text is likely to hold, from the column-name row's length.
    const size_t rows = hint_ / std::max<size_t>(line.size() + 1, 8) + 16;
    time_.reserve(rows);
    u_.reserve(rows * in_cols_.size());
    y_.reserve(rows * out_cols_.size());
    return {};
  }

  // Which column is time, which the inputs and outputs: from the options, else '# roles:', else
  // time first, output last, inputs between.
  Error resolve(size_t header_line) {
    if (!units_.empty() && units_.size() != header_.size()) {
      return makeError(ErrorCode::kParse, "'# units:' lists " + std::to_string(units_.size()) +
                                              " units for " + std::to_string(header_.size()) +
                                              " columns");
    }
    if (!roles_.empty() && roles_.size() != header_.size()) {
      return makeError(ErrorCode::kParse, "'# roles:' lists " + std::to_string(roles_.size()) +
                                              " roles for " + std::to_string(header_.size()) +
                                              " columns");
    }
    const auto find = [&](const std::string& name) -> int {
      for (size_t c = 0; c < header_.size(); ++c) {
        if (header_[c] == name) return static_cast<int>(c);
      }
      return -1;
    };
    const auto missing = [&](const char* what, const std::string& name) {
      return makeError(ErrorCode::kInvalidArgument, std::string("missing column: ") + what + " '" +
                                                        name + "' not in the header (line " +
                                                        std::to_string(header_line) + ": " +
                                                        joined(header_) + ")");
    };
    const bool explicit_io = !opt_.input_columns.empty() || !opt_.output_columns.empty();
    if (explicit_io) {
      for (const auto& name : opt_.input_columns) {
        const int c = find(name);
        if (c < 0) return missing("input", name);
        in_cols_.push_back(c);
      }
      for (const auto& name : opt_.output_columns) {
        const int c = find(name);
        if (c < 0) return missing("output", name);
        out_cols_.push_back(c);
      }
    } else if (!roles_.empty()) {
      for (size_t c = 0; c < roles_.size(); ++c) {
        if (roles_[c] == "time")
          time_col_ = static_cast<int>(c);
        else if (roles_[c] == "input")
          in_cols_.push_back(static_cast<int>(c));
        else if (roles_[c] == "output")
          out_cols_.push_back(static_cast<int>(c));
        else if (roles_[c] != "ignore")
          return makeError(ErrorCode::kParse, "'# roles:' column " + std::to_string(c + 1) +
                                                  ": unknown role '" + roles_[c] +
                                                  "' (time, input, output, ignore)");
      }
    } else if (header_.size() >= 3) {
      time_col_ = 0;
      for (size_t c = 1; c + 1 < header_.size(); ++c) in_cols_.push_back(static_cast<int>(c));
      out_cols_.push_back(static_cast<int>(header_.size() - 1));
    }
    if (!opt_.time_column.empty()) {
      time_col_ = find(opt_.time_column);
      if (time_col_ < 0) return missing("time", opt_.time_column);
    } else if (time_col_ < 0 && explicit_io) {
      time_col_ = 0;
      if (std::find(in_cols_.begin(), in_cols_.end(), 0) != in_cols_.end() ||
          std::find(out_cols_.begin(), out_cols_.end(), 0) != out_cols_.end()) {
        return makeError(ErrorCode::kInvalidArgument,
                         "no time column: name it in CsvOptions::time_column");
      }
    }
    if (time_col_ < 0)
      return makeError(ErrorCode::kInvalidArgument,
                       "no time column among " + joined(header_) +
                           " (the first of three or more is time unless a '# roles:' line or "
                           "the caller names one)");
    if (in_cols_.empty()) return makeError(ErrorCode::kInvalidArgument, "no input column selected");
    if (out_cols_.empty())
      return makeError(ErrorCode::kInvalidArgument, "no output column selected");
    // Where each cell of a row goes: -1 nowhere, else a slot in `cells_`.
    dest_.assign(header_.size(), -1);
    dest_[static_cast<size_t>(time_col_)] = 0;
    int slot = 1;
    for (int c : in_cols_) dest_[static_cast<size_t>(c)] = slot++;
    for (int c : out_cols_) dest_[static_cast<size_t>(c)] = slot++;
    cells_.resize(static_cast<size_t>(slot));
    return {};
  }

  Error dataRow(std::string_view line, size_t line_no) {
    const char* p = line.data();
    const char* end = p + line.size();
    size_t c = 0;
    while (true) {
      const char* comma =
          static_cast<const char*>(std::memchr(p, delimiter_, static_cast<size_t>(end - p)));
      const char* stop = comma != nullptr ? comma : end;
      if (c < dest_.size() && dest_[c] >= 0) {
        const std::string_view cell = trimView(std::string_view(p, static_cast<size_t>(stop - p)));
        double v = 0;
        const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
        if (cell.empty() || r.ec != std::errc() || r.ptr != cell.data() + cell.size()) {
          if (r.ec == std::errc::result_out_of_range) {
            return makeError(ErrorCode::kNotFinite, at(line_no, c + 1, header_[c]) + ": '" +
                                                        quotedCell(cell) + "' is out of range");
          }
          const bool decimalComma = delimiter_ != ',' && cell.find(',') != std::string_view::npos;
          return makeError(ErrorCode::kParse,
                           at(line_no, c + 1, header_[c]) + ": '" + quotedCell(cell) +
                               "' is not a number" +
                               (decimalComma ? " (a decimal comma? numbers take a point)" : ""));
        }
        if (!std::isfinite(v)) {
          return makeError(ErrorCode::kNotFinite, at(line_no, c + 1, header_[c]) +
                                                      ": NaN or inf ('" + quotedCell(cell) +
                                                      "') is not allowed");
        }
        cells_[static_cast<size_t>(dest_[c])] = v;
      }
      ++c;
      if (comma == nullptr) break;
      p = comma + 1;
    }
    if (c != header_.size()) {
      return makeError(ErrorCode::kParse, "line " + std::to_string(line_no) + ": expected " +
                                              std::to_string(header_.size()) + " columns, found " +
                                              std::to_string(c));
    }
    if (table_) {
      for (size_t k = 0; k < cells_.size(); ++k) table_->values[k].push_back(cells_[k]);
      table_->rowLines.push_back(line_no);
      return {};
    }
    time_.push_back(cells_[0]);
    const size_t nu = in_cols_.size();
    u_.insert(u_.end(), cells_.begin() + 1, cells_.begin() + 1 + static_cast<long>(nu));
    y_.insert(y_.end(), cells_.begin() + 1 + static_cast<long>(nu), cells_.end());
    ++rows_;
    return {};
  }

  struct Mark {
    size_t row;   // the first data row after a skipped line (or the first of all)
    size_t line;  // its line number
  };

  const CsvOptions& opt_;
  size_t hint_;
  Dataset d_;
  std::vector<std::string> units_, roles_, header_;
  std::optional<double> header_ts_;
  char delimiter_ = ',';
  int time_col_ = -1;
  std::vector<int> in_cols_, out_cols_, dest_;
  std::vector<double> cells_, time_, u_, y_;  // u_, y_ sample-major (Eigen's column-major)
  size_t rows_ = 0;
  std::vector<Mark> marks_;
  std::optional<CsvTable> table_;
};

// Feeds text to a reader line by line.
Error feedText(CsvReader& reader, const std::string& text) {
  size_t line_no = 0;
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    if (Error e = reader.line(std::string_view(text.data() + pos, eol - pos), ++line_no);
        e.code != ErrorCode::kOk)
      return e;
    pos = eol + 1;
  }
  return {};
}

// Feeds an open file to a reader in chunks of 1 MiB; a line cut by a chunk's end is carried
// into the next.
Error feedFile(CsvReader& reader, std::FILE* f) {
  constexpr size_t kChunk = size_t(1) << 20;
  std::vector<char> buf(kChunk);
  size_t kept = 0;  // bytes of an unfinished line at the front of buf
  size_t line_no = 0;
  while (true) {
    if (kept == buf.size()) buf.resize(buf.size() * 2);  // a line longer than the buffer
    const size_t got = std::fread(buf.data() + kept, 1, buf.size() - kept, f);
    if (got == 0 && std::ferror(f)) return makeError(ErrorCode::kIo, "read error");
    const size_t have = kept + got;
    const bool last = got == 0;
    size_t pos = 0;
    while (pos < have) {
      const char* nl = static_cast<const char*>(std::memchr(buf.data() + pos, '\n', have - pos));
      if (nl == nullptr && !last) break;
      const size_t eol = nl != nullptr ? static_cast<size_t>(nl - buf.data()) : have;
      if (Error e = reader.line(std::string_view(buf.data() + pos, eol - pos), ++line_no);
          e.code != ErrorCode::kOk)
        return e;
      pos = eol + 1;
    }
    if (last) return {};
    kept = have - std::min(pos, have);
    std::memmove(buf.data(), buf.data() + std::min(pos, have), kept);
  }
}

// The file's size, for the reader's reservation (0 when it cannot be told).
size_t fileSize(std::FILE* f) {
  size_t size = 0;
  if (std::fseek(f, 0, SEEK_END) == 0) {
    const long end = std::ftell(f);
    size = end > 0 ? static_cast<size_t>(end) : 0;
  }
  std::rewind(f);
  return size;
}

// Opens the file, makes its reader (told the file's size), feeds it and finishes it; errors
// start with the path.
template <class T, class Make, class Finish>
Expected<T> readFile(const std::string& path, Make make, Finish finish) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return makeError(ErrorCode::kIo, "cannot open '" + path + "' for reading");
  CsvReader reader = make(fileSize(f));
  const Error e = feedFile(reader, f);
  std::fclose(f);
  if (e.code != ErrorCode::kOk) return makeError(e.code, path + ": " + e.message);
  Expected<T> r = finish(reader);
  if (!r.ok()) return makeError(r.error().code, path + ": " + r.error().message);
  return r;
}

}  // namespace

Expected<CsvTable> parseCsvTable(const std::string& text) {
  CsvReader reader{CsvReader::TableMode{}};
  if (Error e = feedText(reader, text); e.code != ErrorCode::kOk) return e;
  return reader.finishTable();
}

Expected<CsvTable> readCsvTable(const std::string& path) {
  return readFile<CsvTable>(
      path, [](size_t) { return CsvReader{CsvReader::TableMode{}}; },
      [](CsvReader& r) { return r.finishTable(); });
}

Expected<Dataset> parseCsv(const std::string& text, const CsvOptions& options) {
  CsvReader reader(options, text.size());
  if (Error e = feedText(reader, text); e.code != ErrorCode::kOk) return e;
  return reader.finish();
}

Expected<Dataset> readCsv(const std::string& path, const CsvOptions& options) {
  return readFile<Dataset>(
      path, [&](size_t size) { return CsvReader(options, size); },
      [](CsvReader& r) { return r.finish(); });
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
