// The rig on the host: the wheel radius and the encoder's counts per revolution that turn the
// device's counts into metres, and the bridge's sensor constants that turn its pin volts into
// amperes and volts (SET_RIG, reported back in HELLO_ACK). For the simulated device it is its
// plant preset's; for a real board what the operator entered (the GUI's Connect page,
// motorlab-cli's --wheel-radius, --counts-per-rev, --current-gain, --current-offset,
// --supply-ratio).
//
// RigSync is the one way the host puts it on a device, for the GUI and the CLI alike: it sends
// SET_RIG when the device answers HELLO (unless its HELLO_ACK already reports this rig) and
// whenever the rig changes; after the ACK it asks GET_INFO, and the rig is in force once the
// device's HELLO_ACK reports it (so the link's device info shows it too). A device that is
// driving refuses it (a run's units do not change mid-run): it is sent again at the first idle
// telemetry. applyRig is the same for a caller that waits (motorlab-cli).
//
// Threading: the link's thread (the GUI's).
#pragma once

#include <QObject>
#include <QPointer>
#include <QString>

#include "app/link/device_link.hpp"
#include "core/plant/plant.hpp"

namespace motorlab::app {

// A plant's wheel, encoder and its sensors' nominal constants (core/sim's SenseScale::nominal),
// as SET_RIG carries them.
protocol::SetRig rigOf(const plant::PlantParams<double>& plant);
// "0.130 m wheel, 2000 counts/rev, current 0.045 V/A at 1.500 V, supply 1:10.0".
QString rigText(const protocol::SetRig& rig);
// The rig a device reported in its HELLO_ACK.
inline protocol::SetRig reportedRig(const protocol::HelloAck& info) {
  return protocol::SetRig{info.wheelRadius, info.countsPerRev, info.currentGain, info.currentOffset,
                          info.supplyRatio};
}

class RigSync : public QObject {
  Q_OBJECT

 public:
  explicit RigSync(QObject* parent = nullptr);

  // The device to keep the rig on (null: none). Sent at once if it has answered HELLO.
  void setLink(DeviceLink* link);
  // A new rig (checked by protocol::check before it is sent), sent if a device is there.
  void setRig(const protocol::SetRig& rig);
  const protocol::SetRig& rig() const { return rig_; }
  // The device's HELLO_ACK reports this rig.
  bool inForce() const { return inForce_; }
  // The device refused it while driving; it goes again at the first idle telemetry.
  bool waitingForIdle() const { return retryWhenIdle_; }

 signals:
  // inForce: the device measures with this rig. Else why not (yet): no device, driving (it is
  // sent again when idle), or the device's or the host's refusal naming the field.
  void stateChanged(bool inForce, const QString& why);

 private:
  void send();
  void onHello(const protocol::HelloAck& info);
  void setState(bool inForce, const QString& why);

  QPointer<DeviceLink> link_;
  QList<QMetaObject::Connection> connections_;
  protocol::SetRig rig_{};
  bool inForce_ = false;
  int pendingSeq_ = -1;         // the SET_RIG waiting for its answer
  bool retryWhenIdle_ = false;  // refused while driving
  bool acked_ = false;          // the device ACKed rig_: its HELLO_ACK must report it
};

// Puts the rig on a connected device and waits (at most timeoutMs) until it is in force. False
// with error set: the device refused it (the field named), stayed driving, or did not answer.
bool applyRig(DeviceLink& link, const protocol::SetRig& rig, int timeoutMs, QString& error);

}  // namespace motorlab::app
