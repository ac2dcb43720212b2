#include "app/session/recording.hpp"

#include <QStringList>
#include <cmath>
#include <cstdio>

namespace motorlab::app {

namespace {
// Shortest decimal that reads back to the same double.
QByteArray formatNumber(double v) {
  char buf[32];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return QByteArray(buf);
}
}  // namespace

bool RecordingWriter::open(const QString& path, const QList<RecordingColumn>& columns, double ts,
                           const QList<QPair<QString, QString>>& metadata, QString& error) {
  if (columns.isEmpty()) {
    error = QStringLiteral("recording: no columns");
    return false;
  }
  return create(path, error) && writeHeader(columns, ts, metadata, error);
}

bool RecordingWriter::create(const QString& path, QString& error) {
  close();
  columns_ = 0;
  rows_ = 0;
  file_.setFileName(path);
  if (!file_.open(QIODevice::WriteOnly | QIODevice::NewOnly | QIODevice::Text)) {
    error = QStringLiteral("cannot create %1: %2").arg(path, file_.errorString());
    return false;
  }
  return true;
}

bool RecordingWriter::writeHeader(const QList<RecordingColumn>& columns, double ts,
                                  const QList<QPair<QString, QString>>& metadata, QString& error) {
  if (!file_.isOpen()) {
    error = QStringLiteral("recording is not open");
    return false;
  }
  if (columns.isEmpty() || columns_ > 0) {
    error = columns.isEmpty() ? QStringLiteral("recording: no columns")
                              : QStringLiteral("recording: the header is written already");
    return false;
  }
  QStringList names, units, roles;
  for (const auto& c : columns) {
    names << c.name;
    units << c.unit;
    roles << c.role;
  }
  QByteArray header;
  header += "# Ts: " + formatNumber(ts) + "\n";
  header += "# units: " + units.join(',').toUtf8() + "\n";
  header += "# roles: " + roles.join(',').toUtf8() + "\n";
  for (const auto& [key, value] : metadata) {
    QString v = value;
    v.replace('\n', ' ');
    header += "# " + key.toUtf8() + ": " + v.toUtf8() + "\n";
  }
  header += names.join(',').toUtf8() + "\n";
  if (file_.write(header) != header.size() || !file_.flush()) {
    error = QStringLiteral("cannot write %1: %2").arg(file_.fileName(), file_.errorString());
    file_.close();
    return false;
  }
  columns_ = static_cast<int>(columns.size());
  return true;
}

bool RecordingWriter::append(const std::vector<double>& values, QString& error) {
  if (!file_.isOpen()) {
    error = QStringLiteral("recording is not open");
    return false;
  }
  if (static_cast<int>(values.size()) != columns_) {
    error = QStringLiteral("recording: %1 values for %2 columns").arg(values.size()).arg(columns_);
    return false;
  }
  QByteArray line;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i > 0) line += ',';
    line += std::isfinite(values[i]) ? formatNumber(values[i]) : QByteArray("nan");
  }
  line += '\n';
  if (file_.write(line) != line.size() || !file_.flush()) {
    error = QStringLiteral("cannot write %1: %2").arg(file_.fileName(), file_.errorString());
    return false;
  }
  ++rows_;
  return true;
}

void RecordingWriter::close() {
  if (file_.isOpen()) file_.close();
}

QList<RecordingColumn> telemetryColumns(bool sensing) {
  QList<RecordingColumn> columns{
      {"time", "s", "time"},
      {"duty", "%", "input"},
      {"position", "m", "output"},
      {"speed", "m/s", "output"},
      {"estimated_position", "m", "ignore"},
      {"estimated_speed", "m/s", "ignore"},
      {"reference", "m", "ignore"},
      {"encoder_counts", "counts", "ignore"},
      {"qp_iterations", "-", "ignore"},
      {"solve_time", "us", "ignore"},
      {"mode", "-", "ignore"},
      {"status_flags", "-", "ignore"},
      {"device_time", "us", "ignore"},
  };
  if (sensing)
    columns << RecordingColumn{"current", "A", "ignore"}
            << RecordingColumn{"supply", "V", "ignore"};
  return columns;
}

bool hasSensing(const protocol::Telemetry& t) {
  return std::isfinite(t.current) && std::isfinite(t.supply);
}

std::vector<double> telemetryRow(const protocol::Telemetry& t, std::uint32_t firstSample, double ts,
                                 bool sensing) {
  std::vector<double> row{
      static_cast<double>(t.sampleIndex - firstSample) * ts,
      static_cast<double>(t.u),
      static_cast<double>(t.measuredPosition),
      static_cast<double>(t.measuredSpeed),
      static_cast<double>(t.estimatedPosition),
      static_cast<double>(t.estimatedSpeed),
      static_cast<double>(t.reference),
      static_cast<double>(t.encoderCounts),
      static_cast<double>(t.qpIterations),
      static_cast<double>(t.solveTimeUs),
      static_cast<double>(static_cast<int>(t.mode)),
      static_cast<double>(t.statusFlags),
      static_cast<double>(t.timeUs),
  };
  if (sensing) {
    row.push_back(static_cast<double>(t.current));
    row.push_back(static_cast<double>(t.supply));
  }
  return row;
}

}  // namespace motorlab::app
