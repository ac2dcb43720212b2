#include "ui/pages/monitor_panel.hpp"

#include <QGridLayout>

#include "ui/connect/link_manager.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/scope/scope_widget.hpp"

namespace motorlab::ui {

using namespace series;  // the plots' colours (ui/scope/plot_palette.hpp)

MonitorPanel::MonitorPanel(LinkManager& links, QWidget* parent) : QWidget(parent) {
  auto* grid = new QGridLayout(this);
  grid->setContentsMargins(0, 0, 0, 0);
  auto* duty = new ScopeWidget(tr("Duty"), tr("duty [%]"), this);
  duty->setObjectName(QStringLiteral("dutyScope"));
  duty->addChannel(tr("u"), QStringLiteral("%"), kBlue);
  auto* pos = new ScopeWidget(tr("Position"), tr("position [m]"), this);
  pos->setObjectName(QStringLiteral("positionScope"));
  pos->addChannel(tr("reference"), QStringLiteral("m"), kOrange);
  pos->addChannel(tr("estimate"), QStringLiteral("m"), kBlue);
  pos->addChannel(tr("encoder"), QStringLiteral("m"), kGreen);
  auto* speed = new ScopeWidget(tr("Speed"), tr("speed [m/s]"), this);
  speed->setObjectName(QStringLiteral("speedScope"));
  speed->addChannel(tr("estimate"), QStringLiteral("m/s"), kBlue);
  speed->addChannel(tr("encoder"), QStringLiteral("m/s"), kGreen);
  auto* solver = new ScopeWidget(tr("QP solver"), tr("iterations / µs"), this);
  solver->setObjectName(QStringLiteral("solverScope"));
  solver->addChannel(tr("iterations"), QString(), kVermillion);
  solver->addChannel(tr("solve time"), QStringLiteral("µs"), kPurple);
  Q_UNUSED(kSky);
  m_scopes = {duty, pos, speed, solver};
  grid->addWidget(duty, 0, 0);
  grid->addWidget(pos, 0, 1);
  grid->addWidget(speed, 1, 0);
  grid->addWidget(solver, 1, 1);

  connect(&links, &LinkManager::linkChanged, this, [this](app::DeviceLink* link) {
    if (!link) return;
    for (ScopeWidget* s : m_scopes) s->clear();
    m_samples = 0;
    connect(link, &app::DeviceLink::telemetryReceived, this, &MonitorPanel::addTelemetry);
  });
}

void MonitorPanel::addTelemetry(const protocol::Telemetry& t) {
  const double time = static_cast<double>(t.timeUs) * 1e-6;
  m_scopes[0]->append(0, time, t.u);
  m_scopes[1]->appendAll(time, {t.reference, t.estimatedPosition, t.measuredPosition});
  m_scopes[2]->appendAll(time, {t.estimatedSpeed, t.measuredSpeed});
  m_scopes[3]->appendAll(time,
                         {static_cast<double>(t.qpIterations), static_cast<double>(t.solveTimeUs)});
  ++m_samples;
}

}  // namespace motorlab::ui
