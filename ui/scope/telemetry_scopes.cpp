#include "ui/scope/telemetry_scopes.hpp"

#include <QCoreApplication>
#include <cmath>

#include "ui/scope/plot_palette.hpp"
#include "ui/scope/scope_widget.hpp"

namespace motorlab::ui {

namespace {
QString tr(const char* text) {
  return QCoreApplication::translate("TelemetryScopes", text);
}
QString objectName(const QString& prefix, const char* what) {
  QString name = QString::fromLatin1(what);
  if (prefix.isEmpty()) {
    name[0] = name[0].toLower();
    return name;
  }
  return prefix + name;
}
}  // namespace

TelemetryScopes::TelemetryScopes(QWidget* parent, const QString& prefix) {
  auto* pos = new ScopeWidget(tr("Position"), tr("position [m]"), parent);
  pos->setObjectName(objectName(prefix, "PositionScope"));
  pos->addChannel(tr("reference"), QStringLiteral("m"), seriesPen(SeriesKind::kReference));
  pos->addChannel(tr("estimate"), QStringLiteral("m"), seriesPen(SeriesKind::kEstimate));
  pos->addChannel(tr("encoder"), QStringLiteral("m"), seriesPen(SeriesKind::kEncoder));
  auto* speed = new ScopeWidget(tr("Speed"), tr("speed [m/s]"), parent);
  speed->setObjectName(objectName(prefix, "SpeedScope"));
  speed->addChannel(tr("estimate"), QStringLiteral("m/s"), seriesPen(SeriesKind::kEstimate));
  speed->addChannel(tr("encoder"), QStringLiteral("m/s"), seriesPen(SeriesKind::kEncoder));
  auto* duty = new ScopeWidget(tr("Duty"), tr("duty [%]"), parent);
  duty->setObjectName(objectName(prefix, "DutyScope"));
  duty->addChannel(tr("u"), QStringLiteral("%"), seriesPen(SeriesKind::kDuty));
  auto* solver = new ScopeWidget(tr("QP solver"), tr("iterations"), parent);
  solver->setObjectName(objectName(prefix, "SolverScope"));
  solver->addChannel(tr("iterations"), QString(), seriesPen(SeriesKind::kIterations));
  solver->addChannel(tr("solve time (device)"), QStringLiteral("µs"),
                     seriesPen(SeriesKind::kSolveTime), ScopeWidget::Axis::kRight);
  solver->setAxisLabel(ScopeWidget::Axis::kRight, tr("solve time [µs]"));
  solver->setValueRange(ScopeWidget::Axis::kRight, 0.0, kSolveTimeRangeUs);
  m_scopes = {pos, speed, duty, solver};
  setIterationCap(protocol::SetMpc{}.maxIterations);
}

void TelemetryScopes::setEstimateName(const QString& name) {
  for (ScopeWidget* s : {position(), speed()}) {
    const int channel = s == position() ? 1 : 0;
    s->setChannelName(channel, name);
  }
}

void TelemetryScopes::setIterationCap(int cap) {
  solver()->setValueRange(ScopeWidget::Axis::kLeft, 0.0, std::max(cap, 1) * 1.05);
}

void TelemetryScopes::append(double t, const protocol::Telemetry& s) {
  position()->appendAll(t, {s.reference, s.estimatedPosition, s.measuredPosition});
  speed()->appendAll(t, {s.estimatedSpeed, s.measuredSpeed});
  duty()->append(0, t, s.u);
  const bool solving = s.mode == protocol::Mode::kClosedLoop;
  solver()->appendAll(t, {solving ? static_cast<double>(s.qpIterations) : 0.0,
                          solving ? static_cast<double>(s.solveTimeUs) : 0.0});
}

void TelemetryScopes::clear() {
  for (ScopeWidget* s : m_scopes) s->clear();
}

void TelemetryScopes::setTimeWindow(double seconds) {
  for (ScopeWidget* s : m_scopes) s->setTimeWindow(seconds);
}

}  // namespace motorlab::ui
