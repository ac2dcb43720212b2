#include "app/link/rig_sync.hpp"

#include <QEventLoop>
#include <QTimer>

namespace motorlab::app {

protocol::SetRig rigOf(const plant::PlantParams<double>& plant) {
  protocol::SetRig rig;
  rig.wheelRadius = static_cast<float>(plant.wheelRadius);
  rig.countsPerRev = plant.countsPerRev > 0 ? static_cast<std::uint32_t>(plant.countsPerRev) : 0u;
  rig.currentGain = static_cast<float>(plant.currentSenseGain);
  rig.currentOffset = static_cast<float>(plant.currentSenseOffset);
  rig.supplyRatio = static_cast<float>(plant.supplySenseRatio);
  return rig;
}

QString rigText(const protocol::SetRig& rig) {
  return QStringLiteral("%1 m wheel, %2 counts/rev, current %3 V/A at %4 V, supply 1:%5")
      .arg(static_cast<double>(rig.wheelRadius), 0, 'f', 3)
      .arg(rig.countsPerRev)
      .arg(static_cast<double>(rig.currentGain), 0, 'g', 4)
      .arg(static_cast<double>(rig.currentOffset), 0, 'f', 3)
      .arg(1.0 / static_cast<double>(rig.supplyRatio), 0, 'g', 4);
}

RigSync::RigSync(QObject* parent) : QObject(parent) {}

void RigSync::setLink(DeviceLink* link) {
  for (const auto& c : connections_) disconnect(c);
  connections_.clear();
  link_ = link;
  inForce_ = acked_ = retryWhenIdle_ = false;
  pendingSeq_ = -1;
  if (link == nullptr) {
    setState(false, tr("no device connected"));
    return;
  }
  connections_ << connect(link, &DeviceLink::helloReceived, this, &RigSync::onHello);
  connections_ << connect(link, &DeviceLink::ackReceived, this, [this](quint8 seq, quint8) {
    if (static_cast<int>(seq) != pendingSeq_) return;
    pendingSeq_ = -1;
    acked_ = true;
    link_->send(protocol::GetInfo{});  // in force once its HELLO_ACK reports it
  });
  connections_ << connect(link, &DeviceLink::nackReceived, this, [this](const protocol::Nack& n) {
    if (static_cast<int>(n.seq) != pendingSeq_) return;
    pendingSeq_ = -1;
    retryWhenIdle_ = n.code == protocol::Error::kWrongMode;
    setState(false, retryWhenIdle_ ? tr("sent when the motor is idle")
                                   : tr("the device refused SET_RIG: %1").arg(nackReason(n)));
  });
  connections_ << connect(link, &DeviceLink::telemetryReceived, this,
                          [this](const protocol::Telemetry& t) {
                            if (!retryWhenIdle_ || t.mode != protocol::Mode::kIdle) return;
                            send();
                          });
  if (link->hasDeviceInfo()) {
    onHello(link->deviceInfo());
  } else {
    setState(false, tr("waiting for the device's HELLO_ACK"));
  }
}

void RigSync::setRig(const protocol::SetRig& rig) {
  if (rig == rig_ && inForce_) return;
  rig_ = rig;
  inForce_ = acked_ = false;
  if (link_ && link_->hasDeviceInfo()) {
    send();
  } else {
    setState(false, tr("no device connected"));
  }
}

void RigSync::onHello(const protocol::HelloAck& info) {
  if (reportedRig(info) == rig_) {
    acked_ = false;
    if (!inForce_) setState(true, QString());
    return;
  }
  if (acked_) {
    // It took SET_RIG and reports another rig: say so rather than send it again forever.
    acked_ = false;
    setState(
        false,
        tr("the device took %1 but reports %2").arg(rigText(rig_), rigText(reportedRig(info))));
    return;
  }
  if (pendingSeq_ < 0) send();  // a device that (re)started with its own rig
}

void RigSync::send() {
  retryWhenIdle_ = false;
  pendingSeq_ = link_ ? link_->send(rig_) : -1;
  if (pendingSeq_ < 0) setState(false, link_ ? link_->errorString() : tr("no device connected"));
}

void RigSync::setState(bool inForce, const QString& why) {
  inForce_ = inForce;
  emit stateChanged(inForce, why);
}

bool applyRig(DeviceLink& link, const protocol::SetRig& rig, int timeoutMs, QString& error) {
  error.clear();
  if (!link.hasDeviceInfo()) {
    error = QStringLiteral("cannot send SET_RIG: the device has not answered HELLO");
    return false;
  }
  RigSync sync;
  sync.setRig(rig);
  QEventLoop loop;
  bool refused = false;
  QObject::connect(&sync, &RigSync::stateChanged, &loop, [&](bool inForce, const QString& why) {
    if (inForce) {
      loop.quit();
    } else if (!sync.waitingForIdle()) {
      refused = true;
      error = why;
      loop.quit();
    }
  });
  QTimer::singleShot(timeoutMs, &loop, &QEventLoop::quit);
  sync.setLink(&link);
  if (!sync.inForce() && !refused) loop.exec();
  if (sync.inForce()) return true;
  if (error.isEmpty()) {
    error = QStringLiteral("the device did not take SET_RIG (%1) within %2 ms")
                .arg(rigText(rig))
                .arg(timeoutMs);
  }
  return false;
}

}  // namespace motorlab::app
