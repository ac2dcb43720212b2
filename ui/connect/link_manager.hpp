// LinkManager: owns the GUI's one device link (QGroundControl's rule: only a manager creates
// links). Pages ask it to connect or disconnect and listen to linkChanged(); the link's own
// signals carry everything else. The e-stop goes through here so it always reaches whatever
// link is current.
//
// The GUI's safety limits (SET_LIMITS: the position window and the encoder-minus-estimate
// bound, both on by default) are kept here and sent to every device that answers HELLO, and
// again whenever they change; a device that is driving refuses them until it is idle, when
// they are sent again.
//
// The rig (SET_RIG: wheel radius, encoder counts per revolution, the bridge's sensor constants)
// goes the same way through app::RigSync: the operator's setting to a serial board or the QEMU
// firmware, the plant's own to the simulated device (whose wheel and sensors are its plant's).
//
// Threading: GUI thread only, like the links it owns.
#pragma once

#include <QObject>
#include <QString>
#include <memory>

#include "app/link/device_link.hpp"
#include "app/link/rig_sync.hpp"

namespace motorlab::app {
class QemuLink;
class SimLink;
}  // namespace motorlab::app

namespace motorlab::ui {

class LinkManager : public QObject {
  Q_OBJECT

 public:
  // What the current link talks to (the Firmware page closes a Serial link before flashing).
  enum class Kind { None, Simulated, Serial, Qemu };

  explicit LinkManager(QObject* parent = nullptr);
  ~LinkManager() override;

  // Each closes the current link first. False (with errorOccurred emitted) if it cannot open.
  bool connectSimulated(double timeScale);
  bool connectSerial(const QString& port, qint32 baud, bool autoReconnect);
  // Starts qemu-system-arm with the image (empty: QemuLink::defaultImagePath()) and connects
  // over its pty; blocks until QEMU has printed the pty (well under a second).
  bool connectQemu(const QString& imagePath);
  void disconnectLink();

  app::DeviceLink* link() const { return m_link.get(); }
  // The current link if it is the simulated device (tests read its ground truth), else null.
  app::SimLink* simLink() const;
  // The current link if it is the QEMU firmware (tests read QEMU's process id), else null.
  app::QemuLink* qemuLink() const;
  bool isOpen() const;
  Kind kind() const { return m_link ? m_kind : Kind::None; }

  // Sends protocol::Stop{} on the current link. False if there is no open link.
  bool emergencyStop();

  // The GUI's defaults: the wheel within 10 m of where each run started (a random-PWM
  // excitation's drift is bounded well inside that), the estimate within 0.5 m of the encoder.
  static protocol::SetLimits defaultSafetyLimits() { return protocol::SetLimits{10.0f, 0.5f}; }
  void setSafetyLimits(const protocol::SetLimits& limits);
  const protocol::SetLimits& safetyLimits() const { return m_limits; }
  // The device has acknowledged the current limits.
  bool safetyLimitsInForce() const { return m_limitsInForce; }

  // The operator's rig, for devices that are not the simulated one.
  void setRig(const protocol::SetRig& rig);
  const protocol::SetRig& rig() const { return m_rig; }
  // What the current device is kept on: the operator's, or the simulated plant's.
  const protocol::SetRig& deviceRig() const { return m_rigSync.rig(); }
  bool rigInForce() const { return m_rigSync.inForce(); }

 signals:
  // After a link was created and opened (link != null) or closed and destroyed (null).
  void linkChanged(motorlab::app::DeviceLink* link);
  void errorOccurred(const QString& message);
  // The device took the safety limits (inForce), or has not yet (why: not connected, driving).
  void safetyLimitsChanged(bool inForce, const QString& why);
  // The device measures in deviceRig() (inForce), or has not yet (why).
  void rigChanged(bool inForce, const QString& why);

 private:
  bool adopt(std::unique_ptr<app::DeviceLink> link, Kind kind);
  void sendSafetyLimits();

  std::unique_ptr<app::DeviceLink> m_link;
  std::unique_ptr<app::DeviceLink> m_retired;  // the last closed link, kept one round
  Kind m_kind = Kind::None;
  protocol::SetLimits m_limits = defaultSafetyLimits();
  bool m_limitsInForce = false;
  int m_limitsSeq = -1;        // the SET_LIMITS waiting for its answer
  bool m_limitsRetry = false;  // refused while driving: sent again at the next idle sample
  protocol::SetRig m_rig{};
  app::RigSync m_rigSync;
};

}  // namespace motorlab::ui
