// An identification data set: uniformly sampled input and output channels with names, units
// and provenance, and its CSV form (a '# key: value' header block, a column-name row, data).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/ident/expected.hpp"

namespace motorlab::ident {

struct Channel {
  std::string name;
  std::string unit;
};

// Samples are columns: u is nu x N, y is ny x N, time has N entries [s].
struct Dataset {
  Eigen::VectorXd time;
  Eigen::MatrixXd u;
  Eigen::MatrixXd y;
  std::vector<Channel> inputs;
  std::vector<Channel> outputs;
  double ts = 0.0;  // sample time [s]
  // Provenance, in file order: source, plant, seed, firmware, and anything else.
  std::vector<std::pair<std::string, std::string>> metadata;
  // What the CSV reader took on trust, for the caller to say: a time column not in seconds, and
  // timestamps that jitter about a uniform grid.
  std::vector<std::string> reading_notes;

  Eigen::Index size() const { return time.size(); }
  int nu() const { return static_cast<int>(u.rows()); }
  int ny() const { return static_cast<int>(y.rows()); }
  const std::string* meta(const std::string& key) const;
  void setMeta(const std::string& key, const std::string& value);
};

// Checks sizes, names, finiteness and that ts > 0; the message names the channel at fault.
Error validateDataset(const Dataset& d);

// Fails with a message naming N, the order and the horizon when the data cannot support a
// subspace fit: the block Hankel matrix needs j = N - 2i + 1 >= 2i(nu + ny) + order columns.
Error checkSamplesFor(const Dataset& d, int order, int horizon);
Eigen::Index minSamplesFor(int nu, int ny, int order, int horizon);

struct CsvOptions {
  // Column names. Empty = take them from the file's '# roles:' line (time/input/output);
  // without that line, the first column is time, the last is the output, the rest inputs.
  std::string time_column;
  std::vector<std::string> input_columns;
  std::vector<std::string> output_columns;
  // Largest allowed |dt - Ts| / Ts between consecutive samples (printed times round).
  double time_tolerance = 1e-3;
};

// A CSV file's numbers: the '# key: value' header block, the column-name row, and rows of
// finite numbers all as wide as it. The layer under parseCsv, and the reader of every other
// CSV MotorLab takes (the Track page's reference). Errors give the line and column.
struct CsvTable {
  struct Key {
    std::string key, value;
    std::size_t line = 0;
  };
  std::vector<Key> keys;                    // the header block, in file order
  std::vector<std::string> columns;         // the column names
  std::vector<std::vector<double>> values;  // one vector per column
  std::vector<std::size_t> rowLines;        // the source line of each row
  std::size_t headerLine = 0;
};
Expected<CsvTable> parseCsvTable(const std::string& text);
// Its errors start with the path.
Expected<CsvTable> readCsvTable(const std::string& path);

// Parses CSV text. Header lines '# key: value' before the column-name row; recognised keys:
// 'Ts' [s], 'units' (comma list, one per column), 'roles' (time|input|output|ignore per
// column); other keys become metadata. Errors give the line (1-based) and column. Cells are
// separated by commas, or by semicolons or tabs when the column-name row has no comma. A time
// column in ms, us or ns (its unit, or a name such as t_ms or time [us]) or in min or h (its
// unit) is read in seconds, a time unit it does not know refused; stamps that jitter by up to a
// quarter period about a uniform grid are taken as uniform (both noted in Dataset::reading_notes).
Expected<Dataset> parseCsv(const std::string& text, const CsvOptions& options = {});
Expected<Dataset> readCsv(const std::string& path, const CsvOptions& options = {});

// Writes the format parseCsv reads (round-trip exact: shortest round-trip decimal).
std::string formatCsv(const Dataset& d);
Error writeCsv(const Dataset& d, const std::string& path);

}  // namespace motorlab::ident
