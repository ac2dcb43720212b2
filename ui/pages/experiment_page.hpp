// Experiment page: designs an identification excitation (the fields of protocol::StartExcitation),
// previews it sample for sample as the device will play it (core/signal, in float like the
// device), checks it against the safety limits, runs it on the current link through
// app::RunRecorder with live duty / position / speed scopes and a progress bar, and registers the
// recording in the session (Workspace::addFile "experiment") however the run ends: completed,
// aborted, or cut by a link loss or a device fault (the rows received stay on disk).
//
// Defaults: the paper's random PWM for 60 s, but with |u| in 40..60 % instead of 15..60 %. The
// rig's Coulomb friction costs about 2.5 % of duty whatever the level; with levels close to one
// another it acts as a nearly constant gain loss that a linear model absorbs. Order 4, 8 Hz
// smoothing, validated on another seed's run: 97.9..99.1 % position over six seed pairs at
// 40..60 %, against 94.1..98.7 % at 15..60 % (94.1 % for seeds 1 -> 2, the CLI's replicate).
//
// A telemetry stall (no sample for a quarter of the link's loss timeout) is shown at once as a
// warning; the run ends when DeviceLink declares the link lost (1 s without a valid frame),
// and the device stops the motor by itself on the same timeout. When the link comes back, the
// page sends SET_MODE idle once more.
//
// Presets: the identification experiment's runs (random PWM, the friction map and dead-band
// staircases: app::workflow::identificationRuns), each recorded under its run's name.
//
// Widgets by objectName: presetCombo, kindCombo, amplitudeSpin, minAmplitudeSpin, offsetSpin, holdMinSpin,
// holdMaxSpin, prbsOrderSpin, f0Spin, f1Spin, periodSpin, stepsSpin, durationSpin, seedSpin,
// dutyCapSpin, positionLimitSpin, runButton, abortButton, runProgress, statusLabel, motorLabel,
// previewPlot, previewLabel, experimentDutyScope, experimentPositionScope, experimentSpeedScope.
#pragma once

#include <QElapsedTimer>
#include <QPointer>
#include <QTimer>
#include <QWidget>
#include <memory>
#include <vector>

#include "app/runner/run_recorder.hpp"
#include "core/protocol/messages.hpp"

class QComboBox;
class QCustomPlot;
class QFormLayout;
class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QSpinBox;

namespace motorlab::ui {

class LinkManager;
class ProgressEta;
class ScopeWidget;
class Workspace;

class ExperimentPage : public QWidget {
  Q_OBJECT

 public:
  ExperimentPage(LinkManager& links, Workspace& workspace, QWidget* parent = nullptr);
  ~ExperimentPage() override;

  // The excitation the fields describe (positionLimit included). Fields the chosen kind does not
  // use are adjusted so that they pass the message's checks (e.g. holdMax >= holdMin for PRBS).
  protocol::StartExcitation excitation() const;
  // Sets every field (values outside a field's range are clamped by its spin box).
  void setExcitation(const protocol::StartExcitation& excitation);
  // The identification experiment's run of that name (app::workflow::identificationRuns:
  // random-pwm, friction-map, dead-band) into the fields, the position limit kept; what the
  // preset combo does. The recording is then named after the run.
  void applyPreset(const QString& name);
  // The preset the fields hold (empty: custom; editing a field makes them custom).
  QString preset() const;
  // Safety limit: the largest |offset| + amplitude allowed [duty %].
  void setDutyCap(double percent);
  double dutyCap() const;

  // Checks the fields and the safety limits. False with a message that starts with the field's
  // label ("Hold min: ...").
  bool validateSettings(QString* error = nullptr) const;
  // The samples [duty %] the device will play for the current fields (empty when invalid).
  const std::vector<float>& previewSamples() const { return m_preview; }

  // What Run does: validates, opens a new recording in the session and starts the excitation.
  // False with the reason (nothing is sent when the settings are refused).
  bool startExperiment(QString* error = nullptr);
  // What Abort does: stops the motor and ends the run (the rows so far are kept).
  void abort();
  bool isRunning() const;

  QString statusText() const;
  QString motorText() const;
  // The recording of the last run (empty before the first).
  QString lastRecording() const { return m_lastPath; }

 signals:
  void experimentFinished(const motorlab::app::RunOutcome& outcome);

 private:
  void buildUi();
  void onLinkChanged(app::DeviceLink* link);
  void onLinkState(app::DeviceLink::State state);
  void onSample(const protocol::Telemetry& t);
  void onFinished(const app::RunOutcome& outcome);
  void onWatchdog();
  void updatePreview();
  bool presetMatches() const;
  void updateFieldStates();
  void updateButtons();
  void setStatus(const QString& text, bool warning);

  LinkManager& m_links;
  Workspace& m_workspace;
  QPointer<app::DeviceLink> m_link;
  QPointer<app::RunRecorder> m_run;

  QFormLayout* m_form = nullptr;
  QComboBox* m_preset = nullptr;
  QComboBox* m_kind = nullptr;
  bool m_applyingPreset = false;
  QDoubleSpinBox* m_amplitude = nullptr;
  QDoubleSpinBox* m_minAmplitude = nullptr;
  QDoubleSpinBox* m_offset = nullptr;
  QSpinBox* m_holdMin = nullptr;
  QSpinBox* m_holdMax = nullptr;
  QSpinBox* m_prbsOrder = nullptr;
  QDoubleSpinBox* m_f0 = nullptr;
  QDoubleSpinBox* m_f1 = nullptr;
  QDoubleSpinBox* m_period = nullptr;
  QSpinBox* m_steps = nullptr;
  QDoubleSpinBox* m_duration = nullptr;
  QSpinBox* m_seed = nullptr;
  QDoubleSpinBox* m_dutyCap = nullptr;
  QDoubleSpinBox* m_positionLimit = nullptr;
  QPushButton* m_runButton = nullptr;
  QPushButton* m_abortButton = nullptr;
  QProgressBar* m_progress = nullptr;
  QLabel* m_status = nullptr;
  QLabel* m_motor = nullptr;
  QCustomPlot* m_previewPlot = nullptr;
  QLabel* m_previewLabel = nullptr;
  ScopeWidget* m_dutyScope = nullptr;
  ScopeWidget* m_positionScope = nullptr;
  ScopeWidget* m_speedScope = nullptr;

  std::unique_ptr<ProgressEta> m_eta;
  std::vector<float> m_preview;
  QTimer m_watchdog;            // stall warning and motor label, 10 Hz
  QElapsedTimer m_sinceSample;  // wall time since the last telemetry sample
  bool m_haveTelemetry = false;
  protocol::Telemetry m_lastTelemetry{};
  bool m_stallShown = false;
  bool m_lostDuringRun = false;  // send idle again when the link returns
  bool m_haveFirstSample = false;
  std::uint32_t m_firstSample = 0;
  QString m_lastPath;
  QString m_runSummary;
};

}  // namespace motorlab::ui
