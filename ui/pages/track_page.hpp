// Track page: closed-loop tracking runs on the device with the Workspace's model and controller
// (what the Control page designed and the device accepted).
//
// - Reference: step (2 m), sine (2 m amplitude, 10 s period), square, ramp, or a custom CSV
//   streamed to the device in SETPOINT_CHUNKs; reference preview on/off; the run's duration.
// - Estimator: any of the one table's (core/protocol/estimator_names.hpp), the Control page's
//   by default; `friction` and `current` with the friction-aware fit's dead band and levels,
//   `current` also with the armature's R, L, Ke: the fields are prefilled from the Workspace
//   model's fits (and the Control page's upload) and what is in them runs; the friction-aware
//   fit's linear part is SET_MODEL's for friction when the model has one, else the model. The
//   position scope plots the chosen one's estimate against the encoder.
// - Start / Stop (Stop idles the motor). Live scopes, time from the start of the run: position
//   (reference, sensorless estimate, encoder — the paper's Figs 6–8), speed (estimate,
//   encoder), duty, and the QP's iterations and solve time.
// - The run is recorded to the session (runs/track-<kind>-NNN.csv) row by row as telemetry
//   arrives and registered when it ends; a lost link or a device fault ends it, is shown at
//   once (the link declares loss after 1 s of device time), and the rows received stay on disk.
// - A reopened session shows its last run again (scopes and metrics, from the recording).
// - After a run: app::workflow::trackingMetrics (rise time, overshoot, settling time and final
//   error for a step; RMS and max error for the others; all against the encoder; the estimate's
//   drift from the encoder; QP iterations and solve time).
//
// objectNames: referenceCombo, trackAmplitudeSpin, trackPeriodSpin, trackSlopeSpin, csvPathEdit,
// csvBrowseButton, trackPreviewCheck, trackDurationSpin, trackEstimatorCombo, trackDeadBandSpin,
// trackFrictionPositiveSpin, trackFrictionNegativeSpin, trackResistanceSpin, trackInductanceSpin,
// trackBackEmfSpin, startButton, stopButton, trackProgress,
// trackStatus, metricsLabel, trackPositionScope, trackSpeedScope, trackDutyScope, trackSolverScope.
#pragma once

#include <QJsonObject>
#include <QPointer>
#include <QWidget>
#include <memory>
#include <vector>

#include "app/runner/run_recorder.hpp"

class QCheckBox;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QProgressBar;
class QPushButton;
class QSettings;

namespace motorlab::ui {

class LinkManager;
class ProgressEta;
class TelemetryScopes;
class Workspace;

class TrackPage : public QWidget {
  Q_OBJECT

 public:
  enum class Reference { kStep, kSine, kSquare, kRamp, kCsv };

  TrackPage(LinkManager& links, Workspace& workspace, QWidget* parent = nullptr);
  ~TrackPage() override;

  // Settings (the widgets hold them; these set the widgets).
  void setReference(Reference kind);
  Reference reference() const;
  void setAmplitude(double metres);
  void setPeriod(double seconds);
  void setDuration(double seconds);
  void setCsvPath(const QString& path);
  void setReferencePreview(bool on);
  void setEstimator(protocol::EstimatorKind kind);
  protocol::EstimatorKind estimator() const;
  // The friction estimator's constants [duty %]: dead band, levels moving forward / backward.
  void setFriction(double deadBand, double levelPositive, double levelNegative);
  // The current estimator's armature: R [Ω], L [H], Ke [V per m/s].
  void setArmature(double resistance, double inductance, double backEmf);

  // The settings across runs of the program ("track/..." keys).
  void saveSettings(QSettings& settings) const;
  void restoreSettings(const QSettings& settings);

  // Starts a run: false (nothing sent) with the reason in *error and on the page when there is
  // no device, model, controller or session, or the reference is invalid.
  bool startTracking(QString* error = nullptr);
  // Stops the motor and ends the run as aborted.
  void stop();
  bool isRunning() const;

  // The metrics of the last run (app::workflow::trackingMetrics), empty before the first.
  QJsonObject metrics() const { return m_metrics; }
  // The recording of the last run (in the session's runs/ folder).
  QString lastRunPath() const { return m_lastPath; }
  // The samples of the current or last run.
  const std::vector<protocol::Telemetry>& samples() const;

  // A custom reference: one column of positions [m] at the control period, or two columns
  // (time [s], position [m]) interpolated linearly onto it; '#' lines and a header row are
  // skipped. False with the line and the reason in error.
  static bool readReferenceCsv(const QString& path, double ts, std::vector<float>& out,
                               QString& error);

 signals:
  void trackingFinished(const motorlab::app::RunOutcome& outcome);

 private:
  void buildUi();
  void onLinkChanged(app::DeviceLink* link);
  void onSample(const protocol::Telemetry& t);
  void onFinished(const app::RunOutcome& outcome);
  protocol::SetReference referenceMessage() const;
  QString referenceName() const;
  void setStatus(const QString& text, bool error);
  void updateControls();
  void prefillFromModel();  // the friction and armature fields from the Workspace model
  void showMetrics(double seconds);  // m_metrics on the page; seconds: the run's length
  void showLastRun();

  LinkManager& m_links;
  Workspace& m_workspace;
  QPointer<app::DeviceLink> m_link;
  app::RunRecorder* m_run = nullptr;
  protocol::SetReference m_runReference;  // what the current run's metrics score against
  double m_runTs = 0.0;                   // [s] the device's control period during the run
  std::uint32_t m_firstSample = 0;
  bool m_haveFirst = false;
  QJsonObject m_metrics;
  QString m_lastPath;
  QString m_lastSummary;

  QComboBox* m_kind = nullptr;
  QDoubleSpinBox* m_amplitude = nullptr;
  QDoubleSpinBox* m_period = nullptr;
  QDoubleSpinBox* m_slope = nullptr;
  QLineEdit* m_csvPath = nullptr;
  QPushButton* m_csvBrowse = nullptr;
  QCheckBox* m_preview = nullptr;
  QDoubleSpinBox* m_duration = nullptr;
  QComboBox* m_estimator = nullptr;
  QDoubleSpinBox* m_deadBand = nullptr;
  QDoubleSpinBox* m_frictionPositive = nullptr;
  QDoubleSpinBox* m_frictionNegative = nullptr;
  QDoubleSpinBox* m_resistance = nullptr;
  QDoubleSpinBox* m_inductance = nullptr;  // [mH]
  QDoubleSpinBox* m_backEmf = nullptr;
  QPushButton* m_start = nullptr;
  QPushButton* m_stop = nullptr;
  QProgressBar* m_progress = nullptr;
  QLabel* m_status = nullptr;
  QLabel* m_metricsLabel = nullptr;
  std::unique_ptr<TelemetryScopes> m_scopes;
  std::unique_ptr<ProgressEta> m_eta;
};

}  // namespace motorlab::ui
