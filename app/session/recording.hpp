// RecordingWriter: a CSV that grows row by row as data arrives, flushed after every row, so a
// crash or a lost link loses nothing already received. The format is the one core/ident reads
// (ident::parseCsv): '# key: value' header lines (Ts, units, roles, provenance), a column-name
// row, then one row per sample.
#pragma once

#include <QFile>
#include <QList>
#include <QPair>
#include <QString>
#include <vector>

#include "core/protocol/messages.hpp"

namespace motorlab::app {

struct RecordingColumn {
  QString name;
  QString unit;
  QString role;  // time | input | output | ignore
};

class RecordingWriter {
 public:
  RecordingWriter() = default;
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;
  ~RecordingWriter() { close(); }

  // Creates the file (never overwrites one) and writes the header block.
  bool open(const QString& path, const QList<RecordingColumn>& columns, double ts,
            const QList<QPair<QString, QString>>& metadata, QString& error);
  // The same in two steps, for columns known only once the first row is: create() claims the
  // file (never an existing one), writeHeader() writes the header block into it.
  bool create(const QString& path, QString& error);
  bool writeHeader(const QList<RecordingColumn>& columns, double ts,
                   const QList<QPair<QString, QString>>& metadata, QString& error);
  bool hasHeader() const { return columns_ > 0; }
  // One row, as many values as columns; written and flushed at once.
  bool append(const std::vector<double>& values, QString& error);
  void close();

  bool isOpen() const { return file_.isOpen(); }
  qint64 rows() const { return rows_; }
  QString path() const { return file_.fileName(); }

 private:
  QFile file_;
  int columns_ = 0;
  qint64 rows_ = 0;
};

// The columns a telemetry recording has, and one telemetry sample as a row of them. Time is
// the sample index relative to the first sample of the run times Ts, so gaps stay visible.
// With `sensing`, two more at the end: the bridge's current [A] and supply [V] from TELEMETRY.
// A recorder decides it from the run's first sample (a board without sensing reports NaN for
// both and its recordings keep the columns of before; a later NaN is written "nan", which the
// CSV reader refuses). Readers take every column by name, so files without them still load.
QList<RecordingColumn> telemetryColumns(bool sensing = true);
// Whether a sample carries the bridge's readings (both finite).
bool hasSensing(const protocol::Telemetry& t);
std::vector<double> telemetryRow(const protocol::Telemetry& t, std::uint32_t firstSample, double ts,
                                 bool sensing = true);

}  // namespace motorlab::app
