// The four scopes of a device's telemetry, built one way for the Monitor panel and the Track
// page: position (reference, estimate, encoder), speed (estimate, encoder), duty, and the QP
// solver — its iterations on the left axis and the device's solve time [µs] on the right, each
// on a fixed range (0 .. the device's iteration cap, 0 .. kSolveTimeRangeUs) so that a spike
// does not rescale them. Outside closed loop no QP runs: both solver channels read 0 there.
#pragma once

#include <QString>
#include <array>

#include "core/protocol/messages.hpp"

class QWidget;

namespace motorlab::ui {

class ScopeWidget;

class TelemetryScopes {
 public:
  // The Cortex-M4's worst-case budget for one control step is 100 µs (DESIGN.md): the axis
  // shows it with headroom.
  static constexpr double kSolveTimeRangeUs = 150.0;

  // objectNames: <prefix>PositionScope, ...SpeedScope, ...DutyScope, ...SolverScope; with an
  // empty prefix positionScope, speedScope, dutyScope, solverScope.
  TelemetryScopes(QWidget* parent, const QString& objectPrefix);

  ScopeWidget* position() const { return m_scopes[0]; }
  ScopeWidget* speed() const { return m_scopes[1]; }
  ScopeWidget* duty() const { return m_scopes[2]; }
  ScopeWidget* solver() const { return m_scopes[3]; }
  const std::array<ScopeWidget*, 4>& all() const { return m_scopes; }

  // The estimate channels' name ("estimate", "sensorless estimate", "Kalman estimate").
  void setEstimateName(const QString& name);
  // The iterations axis ends at the device's cap (HELLO_ACK maxIterations).
  void setIterationCap(int cap);
  void append(double t, const protocol::Telemetry& s);
  void clear();
  void setTimeWindow(double seconds);

 private:
  std::array<ScopeWidget*, 4> m_scopes{};
};

}  // namespace motorlab::ui
