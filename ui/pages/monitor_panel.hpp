// Monitor: four live scopes fed from the current link's TELEMETRY (ui/scope/telemetry_scopes):
// duty; position (reference, estimate, encoder); speed (estimate, encoder); QP iterations and
// the device's solve time, each on its own axis. Time axis: device time [s]. Scopes are cleared
// when a new link connects.
//
// objectNames: dutyScope, positionScope, speedScope, solverScope.
#pragma once

#include <QWidget>
#include <array>
#include <memory>

#include "app/link/device_link.hpp"

namespace motorlab::ui {

class LinkManager;
class ScopeWidget;
class TelemetryScopes;

class MonitorPanel : public QWidget {
  Q_OBJECT

 public:
  explicit MonitorPanel(LinkManager& links, QWidget* parent = nullptr);
  ~MonitorPanel() override;

  ScopeWidget* dutyScope() const { return m_scopes[0]; }
  ScopeWidget* positionScope() const { return m_scopes[1]; }
  ScopeWidget* speedScope() const { return m_scopes[2]; }
  ScopeWidget* solverScope() const { return m_scopes[3]; }
  const std::array<ScopeWidget*, 4>& scopes() const { return m_scopes; }

  // What telemetryReceived does; public so a benchmark can feed samples without a link.
  void addTelemetry(const protocol::Telemetry& t);
  quint64 samplesReceived() const { return m_samples; }

 private:
  std::unique_ptr<TelemetryScopes> m_telemetry;
  std::array<ScopeWidget*, 4> m_scopes{};  // duty, position, speed, solver
  quint64 m_samples = 0;
};

}  // namespace motorlab::ui
