#include "ui/connect/link_manager.hpp"

#include <QCursor>
#include <QGuiApplication>

#include "app/link/link_factory.hpp"
#include "app/link/qemu_link.hpp"
#include "app/link/sim_link.hpp"

namespace motorlab::ui {

LinkManager::LinkManager(QObject* parent) : QObject(parent) {
  connect(&m_rigSync, &app::RigSync::stateChanged, this, &LinkManager::rigChanged);
}

LinkManager::~LinkManager() {
  // Listeners may be half destroyed by now (siblings in a widget tree): close silently.
  if (m_link) {
    m_link->blockSignals(true);
    m_link->close();
  }
}

bool LinkManager::connectSimulated(double timeScale) {
  auto sim = std::make_unique<app::SimLink>();
  sim->setTimeScale(timeScale);
  return adopt(std::move(sim), Kind::Simulated);
}

bool LinkManager::connectSerial(const QString& port, qint32 baud, bool autoReconnect) {
  return adopt(app::makeSerialLink(port, baud, autoReconnect), Kind::Serial);
}

bool LinkManager::connectQemu(const QString& imagePath) {
  auto qemu = std::make_unique<app::QemuLink>();
  qemu->setImagePath(imagePath);
  // Opening waits for QEMU to start and print its pty (usually well under a second, at most
  // 10 s) on this thread: say so with the cursor.
  QGuiApplication::setOverrideCursor(QCursor(Qt::WaitCursor));
  const bool ok = adopt(std::move(qemu), Kind::Qemu);
  QGuiApplication::restoreOverrideCursor();
  return ok;
}

bool LinkManager::adopt(std::unique_ptr<app::DeviceLink> link, Kind kind) {
  disconnectLink();
  if (!link->open()) {
    emit errorOccurred(
        tr("cannot connect to the %1: %2").arg(link->description(), link->errorString()));
    return false;
  }
  m_link = std::move(link);
  m_kind = kind;
  m_limitsInForce = false;
  app::DeviceLink* l = m_link.get();
  connect(l, &app::DeviceLink::helloReceived, this, [this] { sendSafetyLimits(); });
  connect(l, &app::DeviceLink::ackReceived, this, [this](quint8 seq, quint8) {
    if (static_cast<int>(seq) != m_limitsSeq) return;
    m_limitsSeq = -1;
    m_limitsInForce = true;
    emit safetyLimitsChanged(true, QString());
  });
  connect(l, &app::DeviceLink::nackReceived, this, [this](const protocol::Nack& n) {
    if (static_cast<int>(n.seq) != m_limitsSeq) return;
    m_limitsSeq = -1;
    m_limitsRetry = n.code == protocol::Error::kWrongMode;  // driving: again when idle
    emit safetyLimitsChanged(
        false, m_limitsRetry ? tr("sent when the motor is idle") : app::nackReason(n));
  });
  connect(l, &app::DeviceLink::telemetryReceived, this, [this](const protocol::Telemetry& t) {
    if (!m_limitsRetry || t.mode != protocol::Mode::kIdle) return;
    m_limitsRetry = false;
    sendSafetyLimits();
  });
  // The simulated device's rig is its plant's; any other device's is the operator's.
  const app::SimLink* sim = simLink();
  m_rigSync.setRig(sim != nullptr ? app::rigOf(sim->plantParams()) : m_rig);
  m_rigSync.setLink(l);
  emit linkChanged(l);
  return true;
}

void LinkManager::setRig(const protocol::SetRig& rig) {
  m_rig = rig;
  if (m_link && m_kind != Kind::Simulated) m_rigSync.setRig(rig);
}

void LinkManager::setSafetyLimits(const protocol::SetLimits& limits) {
  if (limits == m_limits && m_limitsInForce) return;
  m_limits = limits;
  m_limitsInForce = false;
  sendSafetyLimits();
}

void LinkManager::sendSafetyLimits() {
  if (!m_link || !m_link->hasDeviceInfo()) {
    emit safetyLimitsChanged(false, tr("no device connected"));
    return;
  }
  m_limitsSeq = m_link->send(m_limits);
  if (m_limitsSeq < 0) emit safetyLimitsChanged(false, m_link->errorString());
}

void LinkManager::disconnectLink() {
  if (!m_link) return;
  std::unique_ptr<app::DeviceLink> old = std::move(m_link);
  m_kind = Kind::None;
  m_limitsInForce = false;
  m_limitsRetry = false;
  m_limitsSeq = -1;
  m_rigSync.setLink(nullptr);
  old->close();
  emit linkChanged(nullptr);
  // Not deleted now: this may run inside one of its own signals (a Disconnect clicked while
  // it emits). The one before it is long done and goes.
  m_retired = std::move(old);
}

app::SimLink* LinkManager::simLink() const {
  return m_kind == Kind::Simulated ? static_cast<app::SimLink*>(m_link.get()) : nullptr;
}

app::QemuLink* LinkManager::qemuLink() const {
  return m_kind == Kind::Qemu ? static_cast<app::QemuLink*>(m_link.get()) : nullptr;
}

bool LinkManager::isOpen() const {
  return m_link && m_link->state() != app::DeviceLink::State::Disconnected;
}

bool LinkManager::emergencyStop() {
  if (!isOpen()) return false;
  return m_link->send(protocol::Stop{}) >= 0;
}

}  // namespace motorlab::ui
