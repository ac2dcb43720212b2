// Connect page: choose the device (simulated device, QEMU firmware, a serial port with its
// VID/PID), connect/disconnect, and watch the device info (HELLO_ACK) and the link's health.
// The page never creates a link itself: it asks the LinkManager.
//
// "QEMU firmware" runs the QEMU image (default: the firmware build's or the installed one)
// in qemu-system-arm; the entry is disabled, its tooltip saying why, while qemu-system-arm or
// the image is missing. The image row stays usable so that choosing an image enables it.
//
// Widgets by objectName (tests find them so): deviceCombo, simSpeedSpin, qemuImageEdit,
// qemuImageBrowse, baudCombo, autoReconnectCheck, refreshPortsButton, connectButton,
// infoFirmware, infoBoard, infoProtocol, infoLimits, infoTiming, healthState, healthRate,
// healthBytes, healthCrc, healthFraming, healthLost, healthNacks, healthRtt, healthDevice (the
// device's own counters, LINK_COUNTERS), positionWindowSpin, divergenceSpin, limitsStatus,
// limitsUndoButton, infoRig (the rig the device reports), wheelRadiusSpin, countsPerRevSpin,
// currentGainSpin, currentOffsetSpin, supplyRatioSpin, rigUndoButton, rigStatus.
//
// Safety limits: the position window and the encoder-minus-estimate bound the device enforces
// in every driving mode (SET_LIMITS), on by default (LinkManager::defaultSafetyLimits), 0 = off;
// kept in the settings and sent to every device that connects, with Undo back through the edits.
//
// Rig: the wheel radius and encoder counts per revolution that turn counts into metres, and the
// bridge's current-sensor gain and offset and supply-divider ratio that turn pin volts into
// amperes and volts (SET_RIG), for a serial board or the QEMU firmware; kept in the settings,
// sent to every such device that connects and whenever they change (before any experiment),
// editable only while the motor is idle, with Undo back through the edits. The simulated device
// measures with its plant's own rig.
#pragma once

#include <QTimer>
#include <QWidget>
#include <vector>

#include "app/link/device_link.hpp"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QSettings;
class QSpinBox;

namespace motorlab::ui {

class LinkManager;

class ConnectPage : public QWidget {
  Q_OBJECT

 public:
  static constexpr int kPortRefreshMs = 2000;

  explicit ConnectPage(LinkManager& links, QWidget* parent = nullptr);

  // "sim", "qemu" or "serial:<path>".
  QString currentChoice() const;
  bool selectChoice(const QString& choice);
  // Connects with the current choice (what the Connect button does when disconnected).
  bool connectCurrent();

  void saveSettings(QSettings& settings) const;
  void restoreSettings(const QSettings& settings);

  // Re-reads the serial ports and whether QEMU can run now (the timer does it every
  // kPortRefreshMs).
  void refreshPorts();
  // The QEMU image the "QEMU firmware" entry runs.
  QString qemuImage() const;
  void setQemuImage(const QString& path);

 private:
  void onLinkChanged(app::DeviceLink* link);
  void onHello(const protocol::HelloAck& info);
  void updateHealth();
  void updateControls();
  void updateQemuEntry();
  QString qemuUnavailableReason() const;  // empty when QEMU can run the chosen image
  bool qemuAvailable() const;
  void applySafetyLimits();
  void applyRigEdit();
  void undoRigEdit();
  protocol::SetLimits shownSafetyLimits() const;
  void undoSafetyLimitsEdit();
  void showRig(const protocol::SetRig& rig);  // into the spins, without an edit
  void updateRigStatus(bool inForce, const QString& why);

  LinkManager& m_links;
  app::DeviceLink* m_link = nullptr;
  QComboBox* m_device = nullptr;
  QDoubleSpinBox* m_simSpeed = nullptr;
  QLineEdit* m_qemuImage = nullptr;
  QPushButton* m_qemuBrowse = nullptr;
  QComboBox* m_baud = nullptr;
  QCheckBox* m_autoReconnect = nullptr;
  QPushButton* m_refresh = nullptr;
  QPushButton* m_connect = nullptr;
  QLabel* m_infoFirmware = nullptr;
  QLabel* m_infoBoard = nullptr;
  QLabel* m_infoProtocol = nullptr;
  QLabel* m_infoLimits = nullptr;
  QLabel* m_infoTiming = nullptr;
  QLabel* m_healthState = nullptr;
  QLabel* m_healthRate = nullptr;
  QLabel* m_healthDevice = nullptr;
  QDoubleSpinBox* m_positionWindow = nullptr;
  QDoubleSpinBox* m_divergence = nullptr;
  QLabel* m_limitsStatus = nullptr;
  QLabel* m_infoRig = nullptr;
  QDoubleSpinBox* m_wheelRadius = nullptr;
  QSpinBox* m_countsPerRev = nullptr;
  QDoubleSpinBox* m_currentGain = nullptr;
  QDoubleSpinBox* m_currentOffset = nullptr;
  QDoubleSpinBox* m_supplyRatio = nullptr;
  QPushButton* m_rigUndo = nullptr;
  QLabel* m_rigStatus = nullptr;
  std::vector<protocol::SetRig> m_rigUndoStack;  // the rig before each edit
  QPushButton* m_limitsUndo = nullptr;
  std::vector<protocol::SetLimits> m_limitsUndoStack;  // the safety limits before each edit
  bool m_driving = false;                        // the device's last telemetry was not idle
  QLabel* m_healthBytes = nullptr;
  QLabel* m_healthCrc = nullptr;
  QLabel* m_healthFraming = nullptr;
  QLabel* m_healthLost = nullptr;
  QLabel* m_healthNacks = nullptr;
  QLabel* m_healthRtt = nullptr;
  QTimer m_portTimer;
  QStringList m_portPaths;  // what the combo shows now
};

}  // namespace motorlab::ui
