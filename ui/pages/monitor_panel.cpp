#include "ui/pages/monitor_panel.hpp"

#include <QGridLayout>

#include "ui/connect/link_manager.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/scope/telemetry_scopes.hpp"

namespace motorlab::ui {

MonitorPanel::MonitorPanel(LinkManager& links, QWidget* parent)
    : QWidget(parent), m_telemetry(std::make_unique<TelemetryScopes>(this, QString())) {
  auto* grid = new QGridLayout(this);
  grid->setContentsMargins(0, 0, 0, 0);
  const TelemetryScopes& t = *m_telemetry;
  m_scopes = {t.duty(), t.position(), t.speed(), t.solver()};
  grid->addWidget(t.duty(), 0, 0);
  grid->addWidget(t.position(), 0, 1);
  grid->addWidget(t.speed(), 1, 0);
  grid->addWidget(t.solver(), 1, 1);

  connect(&links, &LinkManager::linkChanged, this, [this](app::DeviceLink* link) {
    if (!link) return;
    m_telemetry->clear();
    m_samples = 0;
    connect(link, &app::DeviceLink::telemetryReceived, this, &MonitorPanel::addTelemetry);
    connect(link, &app::DeviceLink::helloReceived, this, [this](const protocol::HelloAck& h) {
      m_telemetry->setIterationCap(h.maxIterations);
    });
  });
}

MonitorPanel::~MonitorPanel() = default;

void MonitorPanel::addTelemetry(const protocol::Telemetry& t) {
  m_telemetry->append(static_cast<double>(t.timeUs) * 1e-6, t);
  ++m_samples;
}

}  // namespace motorlab::ui
