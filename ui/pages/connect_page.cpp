#include "ui/pages/connect_page.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QSettings>
#include <QSignalBlocker>
#include <QSpinBox>
#include <QStandardItemModel>
#include <QStandardPaths>
#include <QVBoxLayout>

#include "app/flash/flasher.hpp"
#include "app/link/link_factory.hpp"
#include "app/link/qemu_link.hpp"
#include "app/link/sim_link.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/protocol_text.hpp"

namespace motorlab::ui {

namespace {
constexpr int kQemuRow = 1;
const QString kSim = QStringLiteral("sim");
const QString kQemu = QStringLiteral("qemu");
const QString kSerialPrefix = QStringLiteral("serial:");

QLabel* valueLabel(const QString& name, const QString& tip, QWidget* parent) {
  auto* l = new QLabel(QStringLiteral("—"), parent);
  l->setObjectName(name);
  l->setToolTip(tip);
  l->setTextInteractionFlags(Qt::TextSelectableByMouse);
  // Wrapped: the device's rig and its link counters (which grow all day) fit a 1280 px window.
  l->setWordWrap(true);
  return l;
}
}  // namespace

ConnectPage::ConnectPage(LinkManager& links, QWidget* parent) : QWidget(parent), m_links(links) {
  auto* outer = new QVBoxLayout(this);

  // --- Device choice ---------------------------------------------------------------------
  auto* choose = new QGroupBox(tr("Device"), this);
  auto* form = new QFormLayout(choose);
  form->setFieldGrowthPolicy(QFormLayout::FieldsStayAtSizeHint);
  m_device = new QComboBox(choose);
  m_device->setObjectName(QStringLiteral("deviceCombo"));
  m_device->setToolTip(
      tr("The simulated device runs the firmware's logic in-process on a "
         "simulated motor; serial ports show their USB VID:PID"));
  m_device->setSizeAdjustPolicy(QComboBox::AdjustToContents);
  m_device->setMinimumWidth(fontMetrics().averageCharWidth() * 40);
  m_device->addItem(tr("Simulated device"), kSim);
  m_device->addItem(tr("QEMU firmware"), kQemu);  // enabled by updateQemuEntry()
  m_refresh = new QPushButton(tr("Refresh"), choose);
  m_refresh->setObjectName(QStringLiteral("refreshPortsButton"));
  m_refresh->setToolTip(tr("Re-read the serial ports now (they are re-read every %1 s anyway)")
                            .arg(kPortRefreshMs / 1000));
  auto* deviceRow = new QHBoxLayout;
  deviceRow->addWidget(m_device, 1);
  deviceRow->addWidget(m_refresh);
  form->addRow(tr("Connect to:"), deviceRow);

  m_simSpeed = new QDoubleSpinBox(choose);
  m_simSpeed->setObjectName(QStringLiteral("simSpeedSpin"));
  m_simSpeed->setRange(0.1, 50.0);
  m_simSpeed->setDecimals(1);
  m_simSpeed->setValue(1.0);
  m_simSpeed->setSuffix(QStringLiteral(" ×"));
  m_simSpeed->setToolTip(
      tr("Simulated device time per wall-clock time (1 × = real time); the "
         "heartbeat and the 1 s loss timeout scale with it"));
  form->addRow(tr("Simulation speed:"), m_simSpeed);

  m_qemuImage = new QLineEdit(app::QemuLink::defaultImagePath(), choose);
  m_qemuImage->setObjectName(QStringLiteral("qemuImageEdit"));
  m_qemuImage->setMinimumWidth(fontMetrics().averageCharWidth() * 36);
  m_qemuImage->setToolTip(
      tr("The QEMU firmware image (motorlab-fw-qemu.elf, from the firmware build or the "
         "installation) that qemu-system-arm -M netduinoplus2 runs in real time"));
  m_qemuBrowse = new QPushButton(tr("Browse…"), choose);
  m_qemuBrowse->setObjectName(QStringLiteral("qemuImageBrowse"));
  m_qemuBrowse->setToolTip(tr("Choose the QEMU firmware image (.elf)"));
  auto* qemuRow = new QHBoxLayout;
  qemuRow->addWidget(m_qemuImage, 1);
  qemuRow->addWidget(m_qemuBrowse);
  form->addRow(tr("QEMU image:"), qemuRow);

  m_baud = new QComboBox(choose);
  m_baud->setObjectName(QStringLiteral("baudCombo"));
  for (int b : {9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600})
    m_baud->addItem(QString::number(b), b);
  m_baud->setCurrentIndex(m_baud->findData(115200));
  m_baud->setToolTip(tr("Serial baud rate [bit/s]; the firmware uses 115200"));
  form->addRow(tr("Baud rate:"), m_baud);

  m_autoReconnect = new QCheckBox(tr("Reconnect automatically when the port returns"), choose);
  m_autoReconnect->setObjectName(QStringLiteral("autoReconnectCheck"));
  m_autoReconnect->setChecked(true);
  m_autoReconnect->setToolTip(tr("Retry an unplugged serial port every 1 s until it is back"));
  form->addRow(QString(), m_autoReconnect);

  m_connect = new QPushButton(tr("Connect"), choose);
  m_connect->setObjectName(QStringLiteral("connectButton"));
  m_connect->setDefault(true);
  form->addRow(QString(), m_connect);
  // The device and the limits it enforces side by side, what it said and the link's health
  // below: everything in view at 1280 x 800.
  auto* top = new QHBoxLayout;
  top->addWidget(choose, 3);
  outer->addLayout(top);

  auto* columns = new QHBoxLayout;
  // --- Device info -----------------------------------------------------------------------
  auto* info = new QGroupBox(tr("Device information (HELLO_ACK)"), this);
  auto* infoForm = new QFormLayout(info);
  m_infoFirmware =
      valueLabel(QStringLiteral("infoFirmware"), tr("Firmware version and git hash"), info);
  m_infoBoard =
      valueLabel(QStringLiteral("infoBoard"), tr("The board the firmware was built for"), info);
  m_infoProtocol = valueLabel(QStringLiteral("infoProtocol"), tr("Wire protocol version"), info);
  m_infoLimits =
      valueLabel(QStringLiteral("infoLimits"),
                 tr("Compile-time limits: model order nx, outputs ny, horizons Np, Nc"), info);
  m_infoTiming = valueLabel(
      QStringLiteral("infoTiming"),
      tr("Control period [ms], highest telemetry rate [Hz], setpoint buffer [samples]"), info);
  infoForm->addRow(tr("Firmware:"), m_infoFirmware);
  infoForm->addRow(tr("Board:"), m_infoBoard);
  infoForm->addRow(tr("Protocol:"), m_infoProtocol);
  infoForm->addRow(tr("Limits:"), m_infoLimits);
  infoForm->addRow(tr("Timing:"), m_infoTiming);
  m_infoRig = valueLabel(QStringLiteral("infoRig"),
                         tr("The wheel radius and encoder counts per revolution the device "
                            "measures positions with"),
                         info);
  infoForm->addRow(tr("Rig:"), m_infoRig);
  columns->addWidget(info, 1);

  // --- Link health -----------------------------------------------------------------------
  auto* health = new QGroupBox(tr("Link health"), this);
  auto* healthForm = new QFormLayout(health);
  m_healthState =
      valueLabel(QStringLiteral("healthState"),
                 tr("Lost = no valid frame for 1 s; the link recovers by itself"), health);
  m_healthRate = valueLabel(QStringLiteral("healthRate"),
                            tr("Valid frames received per second [1/s]"), health);
  m_healthBytes = valueLabel(QStringLiteral("healthBytes"), tr("Bytes received / sent"), health);
  m_healthCrc =
      valueLabel(QStringLiteral("healthCrc"), tr("Frames dropped for a bad CRC-16"), health);
  m_healthFraming = valueLabel(QStringLiteral("healthFraming"),
                               tr("Frames dropped for bad COBS framing or oversize"), health);
  m_healthLost = valueLabel(QStringLiteral("healthLost"),
                            tr("Frames missing by sequence number (sequence errors)"), health);
  m_healthNacks =
      valueLabel(QStringLiteral("healthNacks"), tr("Commands the device refused (NACK)"), health);
  m_healthRtt = valueLabel(QStringLiteral("healthRtt"),
                           tr("Heartbeat round-trip time [ms]: last / mean"), health);
  healthForm->addRow(tr("State:"), m_healthState);
  healthForm->addRow(tr("Frames/s:"), m_healthRate);
  healthForm->addRow(tr("Bytes in/out:"), m_healthBytes);
  healthForm->addRow(tr("CRC errors:"), m_healthCrc);
  healthForm->addRow(tr("Framing errors:"), m_healthFraming);
  healthForm->addRow(tr("Lost frames:"), m_healthLost);
  m_healthDevice = valueLabel(QStringLiteral("healthDevice"),
                              tr("What the device counted on its side (LINK_COUNTERS, once a "
                                 "second): CRC and framing errors, bytes its UART dropped, "
                                 "repeated frames it answered without executing again, lost "
                                 "frames, frames it could not send"),
                              health);
  healthForm->addRow(tr("NACKs:"), m_healthNacks);
  healthForm->addRow(tr("Round trip:"), m_healthRtt);
  healthForm->addRow(tr("Device counts:"), m_healthDevice);
  columns->addWidget(health, 1);

  // --- Safety limits -----------------------------------------------------------------------
  auto* safety = new QGroupBox(tr("Safety limits (every mode that drives the motor)"), this);
  auto* safetyForm = new QFormLayout(safety);
  const protocol::SetLimits defaults = LinkManager::defaultSafetyLimits();
  m_positionWindow = new QDoubleSpinBox(safety);
  m_positionWindow->setObjectName(QStringLiteral("positionWindowSpin"));
  m_positionWindow->setRange(0.0, 1000.0);
  m_positionWindow->setDecimals(2);
  m_positionWindow->setSingleStep(0.5);
  m_positionWindow->setSuffix(QStringLiteral(" m"));
  m_positionWindow->setSpecialValueText(tr("off"));
  m_positionWindow->setValue(defaults.positionWindow);
  m_positionWindow->setToolTip(
      tr("The device stops and latches when the encoder leaves ± this distance from where the "
         "run started (FAULT: position window); 0 = off"));
  m_divergence = new QDoubleSpinBox(safety);
  m_divergence->setObjectName(QStringLiteral("divergenceSpin"));
  m_divergence->setRange(0.0, 100.0);
  m_divergence->setDecimals(3);
  m_divergence->setSingleStep(0.1);
  m_divergence->setSuffix(QStringLiteral(" m"));
  m_divergence->setSpecialValueText(tr("off"));
  m_divergence->setValue(defaults.maxDivergence);
  m_divergence->setToolTip(
      tr("With a model loaded, the device stops and latches when encoder and estimate differ by "
         "more than this (FAULT: estimate diverged); 0 = off. A sensorless estimate drifts by "
         "design: set it to what your runs allow"));
  m_limitsStatus = valueLabel(QStringLiteral("limitsStatus"),
                              tr("Whether the device has taken these limits"), safety);
  m_limitsUndo = new QPushButton(tr("Undo"), safety);
  m_limitsUndo->setObjectName(QStringLiteral("limitsUndoButton"));
  m_limitsUndo->setToolTip(tr("Back to the limits before the last edit"));
  m_limitsUndo->setEnabled(false);
  safetyForm->addRow(tr("Position window:"), m_positionWindow);
  safetyForm->addRow(tr("Encoder − estimate:"), m_divergence);
  safetyForm->addRow(tr("On the device:"), m_limitsStatus);
  safetyForm->addRow(QString(), m_limitsUndo);
  for (QDoubleSpinBox* spin : {m_positionWindow, m_divergence}) {
    spin->setKeyboardTracking(false);
    connect(spin, &QDoubleSpinBox::valueChanged, this, &ConnectPage::applySafetyLimits);
  }
  connect(m_limitsUndo, &QPushButton::clicked, this, &ConnectPage::undoSafetyLimitsEdit);
  connect(&m_links, &LinkManager::safetyLimitsChanged, this,
          [this](bool inForce, const QString& why) {
            m_limitsStatus->setText(inForce ? tr("in force") : tr("not yet: %1").arg(why));
          });
  top->addWidget(safety, 2);

  // --- Rig: geometry and sensors ------------------------------------------------------------
  auto* rig = new QGroupBox(tr("Rig (serial and QEMU boards)"), this);
  auto* rigForm = new QFormLayout(rig);
  const protocol::SetRig rigDefaults;
  m_wheelRadius = new QDoubleSpinBox(rig);
  m_wheelRadius->setObjectName(QStringLiteral("wheelRadiusSpin"));
  m_wheelRadius->setDecimals(4);
  m_wheelRadius->setRange(0.0001 + protocol::kMinWheelRadiusM, protocol::kMaxWheelRadiusM);
  m_wheelRadius->setSingleStep(0.005);
  m_wheelRadius->setSuffix(QStringLiteral(" m"));
  m_wheelRadius->setValue(rigDefaults.wheelRadius);
  m_wheelRadius->setToolTip(
      tr("The radius of the wheel the encoder's shaft turns: every position and speed the device "
         "reports is counts × 2π r / counts per revolution. Changed only while the motor is idle"));
  m_countsPerRev = new QSpinBox(rig);
  m_countsPerRev->setObjectName(QStringLiteral("countsPerRevSpin"));
  m_countsPerRev->setRange(1, static_cast<int>(protocol::kMaxCountsPerRev));
  m_countsPerRev->setValue(static_cast<int>(rigDefaults.countsPerRev));
  m_countsPerRev->setToolTip(
      tr("Encoder counts per wheel revolution (a 500 P/R quadrature encoder: 2000)"));
  // The bridge's sensors: what turns the ADC pins' volts into TELEMETRY's amperes and volts.
  m_currentGain = new QDoubleSpinBox(rig);
  m_currentGain->setObjectName(QStringLiteral("currentGainSpin"));
  m_currentGain->setDecimals(4);
  m_currentGain->setRange(0.0001, 10.0);
  m_currentGain->setSingleStep(0.005);
  m_currentGain->setSuffix(QStringLiteral(" V/A"));
  m_currentGain->setValue(rigDefaults.currentGain);
  m_currentGain->setToolTip(
      tr("The current sensor's gain at its ADC pin (an ACS711-like 15 A sensor: 0.09 V/A). Every "
         "current the device reports, and the current estimator's, is (pin − offset) / gain"));
  m_currentOffset = new QDoubleSpinBox(rig);
  m_currentOffset->setObjectName(QStringLiteral("currentOffsetSpin"));
  m_currentOffset->setDecimals(3);
  m_currentOffset->setRange(-10.0, 10.0);
  m_currentOffset->setSingleStep(0.05);
  m_currentOffset->setSuffix(QStringLiteral(" V"));
  m_currentOffset->setValue(rigDefaults.currentOffset);
  m_currentOffset->setToolTip(
      tr("The current sensor's pin voltage at zero current (mid-supply for a bidirectional "
         "Hall sensor); the current estimator calibrates what is left of it at rest"));
  m_supplyRatio = new QDoubleSpinBox(rig);
  m_supplyRatio->setObjectName(QStringLiteral("supplyRatioSpin"));
  m_supplyRatio->setDecimals(4);
  m_supplyRatio->setRange(0.0001, 1.0);
  m_supplyRatio->setSingleStep(0.005);
  m_supplyRatio->setValue(rigDefaults.supplyRatio);
  m_supplyRatio->setToolTip(
      tr("The supply divider's ratio, pin volts per supply volt (90 k / 10 k: 0.1)"));
  m_rigUndo = new QPushButton(tr("Undo"), rig);
  m_rigUndo->setObjectName(QStringLiteral("rigUndoButton"));
  m_rigUndo->setToolTip(tr("Back to the rig before the last edit"));
  m_rigStatus =
      valueLabel(QStringLiteral("rigStatus"), tr("Whether the device measures with this rig"), rig);
  m_rigStatus->setWordWrap(true);
  rigForm->addRow(tr("Wheel radius:"), m_wheelRadius);
  rigForm->addRow(tr("Counts/rev:"), m_countsPerRev);
  rigForm->addRow(tr("Current sensor:"), m_currentGain);
  rigForm->addRow(tr("… at zero current:"), m_currentOffset);
  rigForm->addRow(tr("Supply divider:"), m_supplyRatio);
  rigForm->addRow(tr("On the device:"), m_rigStatus);
  rigForm->addRow(QString(), m_rigUndo);
  m_countsPerRev->setKeyboardTracking(false);
  connect(m_countsPerRev, &QSpinBox::valueChanged, this, &ConnectPage::applyRigEdit);
  for (QDoubleSpinBox* spin : {m_wheelRadius, m_currentGain, m_currentOffset, m_supplyRatio}) {
    spin->setKeyboardTracking(false);
    connect(spin, &QDoubleSpinBox::valueChanged, this, &ConnectPage::applyRigEdit);
  }
  connect(m_rigUndo, &QPushButton::clicked, this, &ConnectPage::undoRigEdit);
  connect(&m_links, &LinkManager::rigChanged, this, &ConnectPage::updateRigStatus);
  top->addWidget(rig, 2);
  outer->addLayout(columns);
  outer->addStretch(1);

  connect(m_device, qOverload<int>(&QComboBox::currentIndexChanged), this,
          [this](int) { updateControls(); });
  connect(m_refresh, &QPushButton::clicked, this, &ConnectPage::refreshPorts);
  connect(m_qemuImage, &QLineEdit::textChanged, this, [this] {
    updateQemuEntry();
    updateControls();
  });
  connect(m_qemuBrowse, &QPushButton::clicked, this, [this] {
    const QString file =
        QFileDialog::getOpenFileName(this, tr("QEMU firmware image"), QFileInfo(qemuImage()).path(),
                                     tr("ELF images (*.elf);;All files (*)"));
    if (!file.isEmpty()) setQemuImage(file);
  });
  connect(m_connect, &QPushButton::clicked, this, [this] {
    if (m_links.isOpen())
      m_links.disconnectLink();
    else
      connectCurrent();
  });
  connect(&m_links, &LinkManager::linkChanged, this, &ConnectPage::onLinkChanged);
  connect(&m_portTimer, &QTimer::timeout, this, &ConnectPage::refreshPorts);
  m_portTimer.start(kPortRefreshMs);
  refreshPorts();
  updateControls();
}

QString ConnectPage::currentChoice() const {
  return m_device->currentData().toString();
}

bool ConnectPage::selectChoice(const QString& choice) {
  const int i = m_device->findData(choice);
  if (i < 0) return false;
  if (!m_device->model()->flags(m_device->model()->index(i, 0)).testFlag(Qt::ItemIsEnabled))
    return false;
  m_device->setCurrentIndex(i);
  return true;
}

bool ConnectPage::connectCurrent() {
  const QString choice = currentChoice();
  if (choice == kSim) return m_links.connectSimulated(m_simSpeed->value());
  if (choice == kQemu) return qemuAvailable() && m_links.connectQemu(qemuImage());
  if (choice.startsWith(kSerialPrefix))
    return m_links.connectSerial(choice.mid(kSerialPrefix.size()), m_baud->currentData().toInt(),
                                 m_autoReconnect->isChecked());
  return false;
}

QString ConnectPage::qemuImage() const {
  return m_qemuImage->text().trimmed();
}

void ConnectPage::setQemuImage(const QString& path) {
  m_qemuImage->setText(path);
}

QString ConnectPage::qemuUnavailableReason() const {
  if (QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty())
    return tr("qemu-system-arm not found on PATH (Debian: apt install qemu-system-arm)");
  if (!QFileInfo(qemuImage()).isFile())
    return tr("The QEMU firmware image %1 is not there: build it (cmake --preset firmware && "
              "cmake --build --preset firmware) or choose one under QEMU image")
        .arg(qemuImage().isEmpty() ? tr("(none chosen)") : qemuImage());
  // A file that is not the firmware only makes QEMU crash on its first instruction.
  if (const QString problem = app::firmwareImageProblem(qemuImage()); !problem.isEmpty())
    return tr("The QEMU image %1; choose the firmware image (motorlab-fw-qemu.elf)").arg(problem);
  return {};
}

bool ConnectPage::qemuAvailable() const {
  return qemuUnavailableReason().isEmpty();
}

void ConnectPage::updateQemuEntry() {
  auto* model = qobject_cast<QStandardItemModel*>(m_device->model());
  if (!model) return;
  QStandardItem* item = model->item(kQemuRow);
  const QString whyNot = qemuUnavailableReason();
  const Qt::ItemFlags on = Qt::ItemIsEnabled | Qt::ItemIsSelectable;
  item->setFlags(whyNot.isEmpty() ? item->flags() | on : item->flags() & ~on);
  item->setToolTip(whyNot.isEmpty()
                       ? tr("%1 in qemu-system-arm -M netduinoplus2, in real time, over its "
                            "serial pty")
                             .arg(QFileInfo(qemuImage()).fileName())
                       : whyNot);
}

void ConnectPage::refreshPorts() {
  updateQemuEntry();
  updateControls();
  const QList<app::SerialPortEntry> ports = app::listSerialPorts();
  QStringList paths;
  for (const app::SerialPortEntry& p : ports) paths << p.systemPath;
  if (paths == m_portPaths) return;
  const QString keep = currentChoice();
  const QSignalBlocker block(m_device);
  while (m_device->count() > kQemuRow + 1) m_device->removeItem(m_device->count() - 1);
  for (const app::SerialPortEntry& p : ports) {
    m_device->addItem(p.label(), kSerialPrefix + p.systemPath);
    QString tip = tr("%1, manufacturer %2, serial number %3")
                      .arg(p.systemPath, p.manufacturer.isEmpty() ? tr("unknown") : p.manufacturer,
                           p.serialNumber.isEmpty() ? tr("unknown") : p.serialNumber);
    if (p.looksLikeStLink()) tip += tr("; an ST-LINK (the Discovery board's probe)");
    m_device->setItemData(m_device->count() - 1, tip, Qt::ToolTipRole);
  }
  m_portPaths = paths;
  const int i = m_device->findData(keep);
  m_device->setCurrentIndex(i >= 0 ? i : 0);
  updateControls();
}

void ConnectPage::updateControls() {
  const bool open = m_links.isOpen();
  const QString choice = currentChoice();
  const bool serial = choice.startsWith(kSerialPrefix);
  m_device->setEnabled(!open);
  m_refresh->setEnabled(!open);
  m_simSpeed->setEnabled(!open && choice == kSim);
  m_qemuImage->setEnabled(!open);
  m_qemuBrowse->setEnabled(!open);
  m_baud->setEnabled(!open && serial);
  m_autoReconnect->setEnabled(!open && serial);
  m_connect->setText(open ? tr("Disconnect") : tr("Connect"));
  const bool qemuReady = choice == kQemu && qemuAvailable();
  m_connect->setEnabled(open || choice == kSim || serial || qemuReady);
  for (QWidget* w : std::initializer_list<QWidget*>{m_wheelRadius, m_countsPerRev, m_currentGain,
                                                    m_currentOffset, m_supplyRatio})
    w->setEnabled(!m_driving);
  m_rigUndo->setEnabled(!m_driving && !m_rigUndoStack.empty());
  m_connect->setToolTip(choice == kQemu && !open && !qemuReady
                            ? m_device->itemData(kQemuRow, Qt::ToolTipRole).toString()
                            : tr("Open the link, send HELLO and start the 100 ms heartbeat"));
}

void ConnectPage::onLinkChanged(app::DeviceLink* link) {
  m_link = link;
  m_driving = false;
  updateControls();
  for (QLabel* l :
       {m_infoFirmware, m_infoBoard, m_infoProtocol, m_infoLimits, m_infoTiming, m_infoRig})
    l->setText(QStringLiteral("—"));
  // A simulated device connected elsewhere (motorlab --sim-speed, the demo) shows its own speed.
  if (app::SimLink* sim = m_links.simLink(); sim != nullptr && sim == link) {
    const QSignalBlocker block(m_simSpeed);
    m_simSpeed->setValue(sim->timeScale());
  }
  if (link) {
    connect(link, &app::DeviceLink::helloReceived, this, &ConnectPage::onHello);
    connect(link, &app::DeviceLink::statisticsChanged, this, &ConnectPage::updateHealth);
    connect(link, &app::DeviceLink::stateChanged, this, &ConnectPage::updateHealth);
    connect(link, &app::DeviceLink::deviceCountersReceived, this, &ConnectPage::updateHealth);
    connect(link, &app::DeviceLink::telemetryReceived, this, [this](const protocol::Telemetry& t) {
      const bool driving = t.mode != protocol::Mode::kIdle;
      if (driving == m_driving) return;
      m_driving = driving;  // the rig changes only at rest
      updateControls();
    });
  }
  updateRigStatus(m_links.rigInForce(), link ? QString() : tr("no device connected"));
  updateHealth();
}

protocol::SetLimits ConnectPage::shownSafetyLimits() const {
  return protocol::SetLimits{static_cast<float>(m_positionWindow->value()),
                             static_cast<float>(m_divergence->value())};
}

void ConnectPage::applySafetyLimits() {
  const protocol::SetLimits limits = shownSafetyLimits();
  if (limits == m_links.safetyLimits()) return;
  m_limitsUndoStack.push_back(m_links.safetyLimits());
  m_links.setSafetyLimits(limits);
  m_limitsUndo->setEnabled(true);
}

void ConnectPage::undoSafetyLimitsEdit() {
  if (m_limitsUndoStack.empty()) return;
  const protocol::SetLimits previous = m_limitsUndoStack.back();
  m_limitsUndoStack.pop_back();
  {
    const QSignalBlocker blockWindow(m_positionWindow), blockDivergence(m_divergence);
    m_positionWindow->setValue(previous.positionWindow);
    m_divergence->setValue(previous.maxDivergence);
  }
  m_links.setSafetyLimits(previous);
  m_limitsUndo->setEnabled(!m_limitsUndoStack.empty());
}

void ConnectPage::applyRigEdit() {
  const protocol::SetRig rig{static_cast<float>(m_wheelRadius->value()),
                             static_cast<std::uint32_t>(m_countsPerRev->value()),
                             static_cast<float>(m_currentGain->value()),
                             static_cast<float>(m_currentOffset->value()),
                             static_cast<float>(m_supplyRatio->value())};
  if (rig == m_links.rig()) return;
  m_rigUndoStack.push_back(m_links.rig());
  m_links.setRig(rig);
  updateRigStatus(m_links.rigInForce(), QString());
  updateControls();
}

void ConnectPage::undoRigEdit() {
  if (m_rigUndoStack.empty() || m_driving) return;
  const protocol::SetRig previous = m_rigUndoStack.back();
  m_rigUndoStack.pop_back();
  showRig(previous);
  m_links.setRig(previous);
  updateRigStatus(m_links.rigInForce(), QString());
  updateControls();
}

void ConnectPage::showRig(const protocol::SetRig& rig) {
  const QSignalBlocker blockRadius(m_wheelRadius), blockCounts(m_countsPerRev),
      blockGain(m_currentGain), blockOffset(m_currentOffset), blockRatio(m_supplyRatio);
  m_wheelRadius->setValue(rig.wheelRadius);
  m_countsPerRev->setValue(static_cast<int>(rig.countsPerRev));
  m_currentGain->setValue(rig.currentGain);
  m_currentOffset->setValue(rig.currentOffset);
  m_supplyRatio->setValue(rig.supplyRatio);
}

void ConnectPage::updateRigStatus(bool inForce, const QString& why) {
  const bool simulated = m_link != nullptr && m_links.simLink() == m_link;
  const QString own = app::rigText(m_links.deviceRig());
  const QString pending = why.isEmpty() ? tr("sent, waiting for the device") : why;
  if (simulated) {
    m_rigStatus->setText(inForce ? tr("the simulated plant's: %1").arg(own)
                                 : tr("not yet: %1").arg(pending));
  } else if (m_link == nullptr) {
    m_rigStatus->setText(tr("no device connected"));
  } else {
    m_rigStatus->setText(inForce ? tr("in force") : tr("not yet: %1").arg(pending));
  }
}

void ConnectPage::onHello(const protocol::HelloAck& h) {
  m_infoFirmware->setText(firmwareVersion(h));
  m_infoBoard->setText(boardName(h.board));
  m_infoProtocol->setText(QString::number(h.protocolVersion));
  m_infoLimits->setText(
      tr("nx ≤ %1, ny ≤ %2, Np ≤ %3, Nc ≤ %4").arg(h.maxNx).arg(h.maxNy).arg(h.maxNp).arg(h.maxNc));
  m_infoTiming->setText(tr("control period %1 ms, telemetry ≤ %2 Hz, setpoint buffer %3")
                            .arg(h.controlPeriodUs / 1000.0)
                            .arg(h.maxTelemetryRateHz)
                            .arg(h.setpointBuffer));
  m_infoRig->setText(app::rigText(app::reportedRig(h)));
}

void ConnectPage::updateHealth() {
  if (!m_link) {
    m_healthState->setText(tr("disconnected"));
    for (QLabel* l : {m_healthRate, m_healthBytes, m_healthCrc, m_healthFraming, m_healthLost,
                      m_healthNacks, m_healthRtt, m_healthDevice})
      l->setText(QStringLiteral("—"));
    return;
  }
  if (m_link->hasDeviceCounters()) {
    const protocol::LinkCountersReport& d = m_link->deviceCounters();
    m_healthDevice->setText(tr("CRC %1, framing %2, dropped bytes %3, repeats %4, lost %5, not "
                               "sent %6 (of %7 frames)")
                                .arg(d.crcErrors)
                                .arg(d.framingErrors)
                                .arg(d.droppedBytes)
                                .arg(d.duplicates)
                                .arg(d.lostFrames)
                                .arg(d.txDropped)
                                .arg(d.frames));
  } else {
    m_healthDevice->setText(QStringLiteral("—"));
  }
  const app::LinkStatistics& s = m_link->statistics();
  switch (m_link->state()) {
    case app::DeviceLink::State::Connected:
      m_healthState->setText(tr("connected (%1)").arg(m_link->description()));
      break;
    case app::DeviceLink::State::Lost:
      m_healthState->setText(tr("LOST: no valid frame for 1 s"));
      break;
    case app::DeviceLink::State::Disconnected:
      m_healthState->setText(tr("disconnected"));
      break;
  }
  m_healthRate->setText(QString::number(s.framesPerSecond, 'f', 1));
  m_healthBytes->setText(QStringLiteral("%1 / %2").arg(s.bytesIn).arg(s.bytesOut));
  m_healthCrc->setText(QString::number(s.crcErrors));
  m_healthFraming->setText(QString::number(s.framingErrors));
  m_healthLost->setText(tr("%1 (%2 sequence errors)").arg(s.lostFrames).arg(s.sequenceErrors));
  m_healthNacks->setText(QString::number(s.nacks));
  m_healthRtt->setText(
      s.rttMs < 0
          ? QStringLiteral("—")
          : QStringLiteral("%1 / %2 ms").arg(s.rttMs, 0, 'f', 1).arg(s.rttMeanMs, 0, 'f', 1));
}

void ConnectPage::saveSettings(QSettings& settings) const {
  settings.setValue(QStringLiteral("connect/device"), currentChoice());
  settings.setValue(QStringLiteral("connect/baud"), m_baud->currentData().toInt());
  settings.setValue(QStringLiteral("connect/autoReconnect"), m_autoReconnect->isChecked());
  settings.setValue(QStringLiteral("connect/simSpeed"), m_simSpeed->value());
  settings.setValue(QStringLiteral("connect/qemuImage"), qemuImage());
  settings.setValue(QStringLiteral("safety/positionWindow"), m_positionWindow->value());
  settings.setValue(QStringLiteral("safety/maxDivergence"), m_divergence->value());
  settings.setValue(QStringLiteral("rig/wheelRadius"), m_wheelRadius->value());
  settings.setValue(QStringLiteral("rig/countsPerRev"), m_countsPerRev->value());
  settings.setValue(QStringLiteral("rig/currentGain"), m_currentGain->value());
  settings.setValue(QStringLiteral("rig/currentOffset"), m_currentOffset->value());
  settings.setValue(QStringLiteral("rig/supplyRatio"), m_supplyRatio->value());
}

void ConnectPage::restoreSettings(const QSettings& settings) {
  // A remembered image that is gone (a cleaned build) gives way to the default.
  const QString image = settings.value(QStringLiteral("connect/qemuImage")).toString();
  if (QFileInfo(image).isFile()) setQemuImage(image);
  selectChoice(settings.value(QStringLiteral("connect/device"), kSim).toString());
  const int baud = m_baud->findData(settings.value(QStringLiteral("connect/baud"), 115200).toInt());
  if (baud >= 0) m_baud->setCurrentIndex(baud);
  m_autoReconnect->setChecked(
      settings.value(QStringLiteral("connect/autoReconnect"), true).toBool());
  m_simSpeed->setValue(settings.value(QStringLiteral("connect/simSpeed"), 1.0).toDouble());
  const protocol::SetLimits defaults = LinkManager::defaultSafetyLimits();
  {
    const QSignalBlocker blockWindow(m_positionWindow), blockDivergence(m_divergence);
    m_positionWindow->setValue(
        settings.value(QStringLiteral("safety/positionWindow"), defaults.positionWindow).toDouble());
    m_divergence->setValue(
        settings.value(QStringLiteral("safety/maxDivergence"), defaults.maxDivergence).toDouble());
  }
  m_links.setSafetyLimits(shownSafetyLimits());  // restored, not an edit: nothing to undo
  // A stored rig outside SET_RIG's ranges (an edited file) gives way to the default.
  const protocol::SetRig rigDefaults;
  protocol::SetRig rig{
      settings.value(QStringLiteral("rig/wheelRadius"), rigDefaults.wheelRadius).toFloat(),
      settings.value(QStringLiteral("rig/countsPerRev"), rigDefaults.countsPerRev).toUInt(),
      settings.value(QStringLiteral("rig/currentGain"), rigDefaults.currentGain).toFloat(),
      settings.value(QStringLiteral("rig/currentOffset"), rigDefaults.currentOffset).toFloat(),
      settings.value(QStringLiteral("rig/supplyRatio"), rigDefaults.supplyRatio).toFloat()};
  if (!protocol::check(rig, protocol::kWireLimits).ok()) rig = rigDefaults;
  showRig(rig);
  m_links.setRig(rig);  // restored, not an edit: nothing to undo
  updateControls();
}

}  // namespace motorlab::ui
