// Monitor: four live scopes fed from the current link's TELEMETRY — duty; position
// (reference, sensorless estimate, encoder); speed (estimate, encoder); QP iterations and
// solve time. Time axis: device time [s]. Scopes are cleared when a new link connects.
//
// objectNames: dutyScope, positionScope, speedScope, solverScope.
#pragma once

#include <QWidget>
#include <array>

#include "app/link/device_link.hpp"

namespace motorlab::ui {

class LinkManager;
class ScopeWidget;

class MonitorPanel : public QWidget {
  Q_OBJECT

 public:
  explicit MonitorPanel(LinkManager& links, QWidget* parent = nullptr);

  ScopeWidget* dutyScope() const { return m_scopes[0]; }
  ScopeWidget* positionScope() const { return m_scopes[1]; }
  ScopeWidget* speedScope() const { return m_scopes[2]; }
  ScopeWidget* solverScope() const { return m_scopes[3]; }
  const std::array<ScopeWidget*, 4>& scopes() const { return m_scopes; }

  // What telemetryReceived does; public so a benchmark can feed samples without a link.
  void addTelemetry(const protocol::Telemetry& t);
  quint64 samplesReceived() const { return m_samples; }

 private:
  std::array<ScopeWidget*, 4> m_scopes{};
  quint64 m_samples = 0;
};

}  // namespace motorlab::ui
