#include "app/workflow/recordings.hpp"

#include <cmath>

#include "app/session/recording.hpp"
#include "core/ident/dataset.hpp"

namespace motorlab::app::workflow {

bool readTelemetryRecording(const QString& path, TelemetryRecording& out, QString& error) {
  out = TelemetryRecording{};
  const auto table = ident::readCsvTable(path.toStdString());
  if (!table.ok()) {
    error = QString::fromStdString(table.error().message);
    return false;
  }
  // Each telemetry column by name; a recording from an older version may lack some (zeros;
  // current and supply NaN).
  const QList<RecordingColumn> columns = telemetryColumns();
  std::vector<int> index;
  for (const RecordingColumn& c : columns) {
    int found = -1;
    for (std::size_t i = 0; i < table->columns.size(); ++i)
      if (QString::fromStdString(table->columns[i]) == c.name) found = static_cast<int>(i);
    index.push_back(found);
  }
  if (index[0] < 0 || index[2] < 0) {
    error = QStringLiteral("%1: not a telemetry recording (no time and position columns)").arg(path);
    return false;
  }
  for (const auto& k : table->keys) {
    const QString key = QString::fromStdString(k.key);
    if (key == QLatin1String("Ts")) {
      out.ts = QString::fromStdString(k.value).toDouble();
    } else if (key != QLatin1String("units") && key != QLatin1String("roles")) {
      out.metadata.insert(key, QString::fromStdString(k.value));
    }
  }
  if (!(out.ts > 0)) {
    error = QStringLiteral("%1: no sample time (a '# Ts:' line)").arg(path);
    return false;
  }
  const std::size_t rows = table->values.empty() ? 0 : table->values.front().size();
  out.samples.resize(rows);
  const auto value = [&](int column, std::size_t row) {
    const int i = index[static_cast<std::size_t>(column)];
    return i < 0 ? 0.0 : table->values[static_cast<std::size_t>(i)][row];
  };
  for (std::size_t r = 0; r < rows; ++r) {
    protocol::Telemetry& t = out.samples[r];
    // The columns of telemetryRow, in its order.
    t.sampleIndex = static_cast<std::uint32_t>(std::lround(value(0, r) / out.ts));
    t.u = static_cast<float>(value(1, r));
    t.measuredPosition = static_cast<float>(value(2, r));
    t.measuredSpeed = static_cast<float>(value(3, r));
    t.estimatedPosition = static_cast<float>(value(4, r));
    t.estimatedSpeed = static_cast<float>(value(5, r));
    t.reference = static_cast<float>(value(6, r));
    t.encoderCounts = static_cast<std::int32_t>(value(7, r));
    t.qpIterations = static_cast<std::uint16_t>(value(8, r));
    t.solveTimeUs = static_cast<std::uint16_t>(value(9, r));
    t.mode = static_cast<protocol::Mode>(static_cast<int>(value(10, r)));
    t.statusFlags = static_cast<decltype(t.statusFlags)>(value(11, r));
    t.timeUs = static_cast<std::uint64_t>(value(12, r));
    // The bridge's readings: NaN (not sensed) in a recording without them.
    t.current = index[13] < 0 ? NAN : static_cast<float>(value(13, r));
    t.supply = index[14] < 0 ? NAN : static_cast<float>(value(14, r));
  }
  return true;
}

}  // namespace motorlab::app::workflow
