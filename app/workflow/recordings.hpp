// Reading back what RecordingWriter wrote with telemetryColumns() (experiments and tracking
// runs), so that a reopened session shows its last runs again. Through core/ident's one CSV
// reader (ident::readCsvTable).
#pragma once

#include <QHash>
#include <QString>
#include <vector>

#include "core/protocol/messages.hpp"

namespace motorlab::app::workflow {

struct TelemetryRecording {
  double ts = 0;                            // [s] the header's Ts
  QHash<QString, QString> metadata;         // the header's other "# key: value" lines
  std::vector<protocol::Telemetry> samples; // sampleIndex from 0, one per row
};

// False with the reader's message (file, line and column) when it is not such a recording.
bool readTelemetryRecording(const QString& path, TelemetryRecording& out, QString& error);

}  // namespace motorlab::app::workflow
