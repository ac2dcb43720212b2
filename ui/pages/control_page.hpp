// Control page: the MPC design over the Workspace's model, its previews, and the controller on
// the device.
//
// - Settings: Np, Nc (the paper's Table 1: 30, 4), Ts (shown from the device's HELLO_ACK; the
//   model is discretised at it), R on Δu (0.1), output weights (position 1, speed 0), duty
//   limits (±100 %) and Δu limits, optional position limits, the estimator (sensorless, the
//   paper's, or Kalman on the encoder) and reference preview. Spin ranges are wider than what
//   is valid, so a typo is named ("R must be > 0") instead of silently clamped.
// - Design: the gains Ky and Kmpc (app::workflow::designController), a closed-loop preview on
//   the linear model and on the simulated rig (the real device logic and the nonlinear plant,
//   run offline in virtual time) for a 2 m step and a 2 m sine, and an estimate of the solve
//   time on the STM32.
// - Upload: SET_MODEL, SET_MPC, SET_ESTIMATOR, each after the device ACKed the one before
//   (app::CommandSequence). When all are accepted the design is the Workspace's controller and
//   is saved in the session; a NACK is shown with the device's reason and the previous
//   controller stays, on the device and in the Workspace.
// - Live tuning: while the device runs closed loop, edits of the SET_MPC settings are re-sent
//   as SET_MPC kRetuneDebounceMs after the last edit (the device retunes bumplessly). "Revert to
//   last good" re-sends the controller accepted before the current one; Undo steps back
//   through the edits of the settings.
// - After every accepted SET_MPC the device reports the gains it built (CONTROLLER_INFO); the
//   page compares them with its own design and shows match or mismatch.
//
// objectNames: npSpin, ncSpin, tsLabel, rSpin, positionWeightSpin, speedWeightSpin, uMinSpin,
// uMaxSpin, duMinSpin, duMaxSpin, positionLimitsCheck, yMinSpin, yMaxSpin, estimatorCombo,
// controlPreviewCheck, liveTuningCheck, designButton, uploadButton, revertButton, undoButton,
// gainsLabel, previewMetricsLabel, solveTimeLabel, controlStatus, deviceCheckLabel, stepPlot,
// sinePlot.
#pragma once

#include <QJsonObject>

#include "app/files/controller_file.hpp"
#include <QPointer>
#include <QTimer>
#include <QWidget>
#include <vector>

#include "app/link/device_link.hpp"

class QCheckBox;
class QComboBox;
class QCustomPlot;
class QDoubleSpinBox;
class QLabel;
class QPushButton;
class QSettings;
class QSpinBox;

namespace motorlab::app {
class CommandSequence;
}

namespace motorlab::ui {

class LinkManager;
class Workspace;

class ControlPage : public QWidget {
  Q_OBJECT

 public:
  static constexpr int kRetuneDebounceMs = 300;

  ControlPage(LinkManager& links, Workspace& workspace, QWidget* parent = nullptr);
  ~ControlPage() override;

  // The settings the widgets hold, and setting them all at once (one undo step).
  protocol::SetMpc mpcSettings() const;
  protocol::SetEstimator estimatorSettings() const;
  void setSettings(const protocol::SetMpc& mpc, const protocol::SetEstimator& estimator);

  // The settings across runs of the program ("control/..." keys); restoring is not an edit.
  void saveSettings(QSettings& settings) const;
  void restoreSettings(const QSettings& settings);

  // Validates the settings, computes the gains and both previews. False with the reason
  // (naming the field) in *error and on the page; nothing is sent either way.
  bool design(QString* error = nullptr);
  // Designs, then starts the upload; the device's answer comes as deviceAnswered(). False
  // (nothing sent) when the design fails, there is no device, or the device runs closed loop
  // (a model can only change while stopped; live tuning covers a running controller).
  bool upload(QString* error = nullptr);
  // Re-sends the controller accepted before the current one (SET_MPC alone while the device
  // runs closed loop, the whole upload otherwise) and puts its settings back in the widgets.
  void revert();
  // Puts the settings before the last edit back; false when there is nothing to undo.
  bool undo();

  // The design of the last successful design() (app::workflow::designController's), and its
  // previews: {model_step, model_sine, device_step, device_sine}, each
  // app::workflow::trackingMetrics of that closed loop.
  const app::ControllerFile& designResult() const { return m_design; }
  QJsonObject previewResult() const { return m_previewMetricsByRun; }
  // The controllers the device accepted, oldest first; the last is on the device.
  int acceptedCount() const { return static_cast<int>(m_accepted.size()); }
  protocol::SetMpc acceptedMpc() const;
  bool isBusy() const { return m_sequence != nullptr; }
  // The last CONTROLLER_INFO against the design the device accepted: "matches" (bool),
  // "max_relative_difference" (largest gain difference over the largest gain), "horizons_match";
  // empty before the first report.
  QJsonObject deviceCheck() const { return m_deviceCheck; }

 signals:
  // After an upload, a live retune or a revert: accepted, or the reason it was not.
  void deviceAnswered(bool accepted, const QString& message);

 private:
  struct Accepted {
    protocol::SetMpc mpc;
    protocol::SetEstimator estimator;
    app::ControllerFile design;  // app::workflow::designController's (filled when sent)
  };
  enum class Send { kUpload, kRetune, kRevert };

  void buildUi();
  void onLinkChanged(app::DeviceLink* link);
  void onSettingEdited(QObject* source);
  void applyToWidgets(const protocol::SetMpc& mpc, const protocol::SetEstimator& estimator);
  Accepted currentSettings() const { return {mpcSettings(), estimatorSettings(), {}}; }
  bool deviceInClosedLoop() const;
  double deviceTs() const;
  bool validate(const protocol::SetMpc& m, QString& error) const;
  // Starts a command sequence for what; false with error when it could not start.
  bool sendToDevice(Send what, const Accepted& design, QString& error);
  void onSequenceDone(bool ok, const QString& message);
  void sendRetune();
  void saveController(const Accepted& design, const QString& summary);
  void onControllerInfo(const protocol::ControllerInfo& info);
  void setStatus(const QString& text, bool error);
  void updateButtons();

  LinkManager& m_links;
  Workspace& m_workspace;
  QPointer<app::DeviceLink> m_link;
  protocol::Mode m_deviceMode = protocol::Mode::kIdle;

  QSpinBox* m_np = nullptr;
  QSpinBox* m_nc = nullptr;
  QLabel* m_ts = nullptr;
  QDoubleSpinBox* m_r = nullptr;
  QDoubleSpinBox* m_wPos = nullptr;
  QDoubleSpinBox* m_wSpeed = nullptr;
  QDoubleSpinBox* m_uMin = nullptr;
  QDoubleSpinBox* m_uMax = nullptr;
  QDoubleSpinBox* m_duMin = nullptr;
  QDoubleSpinBox* m_duMax = nullptr;
  QCheckBox* m_posLimits = nullptr;
  QDoubleSpinBox* m_yMin = nullptr;
  QDoubleSpinBox* m_yMax = nullptr;
  QComboBox* m_estimator = nullptr;
  QCheckBox* m_preview = nullptr;
  QCheckBox* m_live = nullptr;
  QPushButton* m_designButton = nullptr;
  QPushButton* m_uploadButton = nullptr;
  QPushButton* m_revertButton = nullptr;
  QPushButton* m_undoButton = nullptr;
  QLabel* m_gains = nullptr;
  QLabel* m_previewMetrics = nullptr;
  QLabel* m_solveTime = nullptr;
  QLabel* m_status = nullptr;
  QLabel* m_deviceCheckLabel = nullptr;
  QCustomPlot* m_stepPlot = nullptr;
  QCustomPlot* m_sinePlot = nullptr;

  app::ControllerFile m_design;
  QJsonObject m_previewMetricsByRun;
  std::vector<Accepted> m_accepted;
  app::CommandSequence* m_sequence = nullptr;
  Send m_sending = Send::kUpload;
  Accepted m_inFlight;
  QTimer m_retune;             // debounce of live edits
  bool m_retuneAgain = false;  // an edit arrived while a retune was in flight
  bool m_expectInfo = false;   // SET_MPC was ACKed: the next CONTROLLER_INFO is its
  QJsonObject m_deviceCheck;

  // Undo: the settings before each edit; edits of one widget in a row are one step.
  std::vector<Accepted> m_undo;
  Accepted m_lastSettings;
  QObject* m_lastEdited = nullptr;
  bool m_applying = false;  // the page itself is setting the widgets
};

}  // namespace motorlab::ui
