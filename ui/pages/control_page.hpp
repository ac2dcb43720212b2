// Control page: the MPC design over the Workspace's model, what it will do, and the controller
// on the device.
//
// - Settings (the "Design" tab): Np, Nc (the paper's Table 1: 30, 4), Ts (shown from the
//   device's HELLO_ACK; the model is discretised at it), R on Δu (0.1), output weights
//   (position 1, speed 0), duty and Δu limits, optional position limits, the estimator (any of
//   core/protocol/estimator_names.hpp; friction and current take their constants, and friction
//   its linear part, from the model's fits, app::workflow::configureEstimator, and are refused
//   naming the missing fit) and reference preview. Spin ranges are wider than what is valid, so a typo is named ("R must
//   be > 0") instead of silently clamped, and Upload and Apply say why they wait.
// - Preview: every edit is designed and previewed in a worker thread (PreviewWorker, debounced
//   by kPreviewDebounceMs): the gains (app::workflow::previewDesign), a 2 m step and a 2 m,
//   10 s sine on the linear model and on the simulated rig (the device logic on the nonlinear
//   plant with the chosen estimator, judged by the encoder), and the solve time on the STM32.
//   The previews are drawn beside the running design's prediction, and the table puts the
//   edited design's figures beside the running one's. Nothing is sent by an edit.
// - Upload (device idle): SET_MODEL, SET_MPC, SET_ESTIMATOR of the previewed design, each after
//   the device ACKed the one before (app::CommandSequence). Accepted: it is the Workspace's
//   controller and is saved in the session; a NACK is shown with the device's reason and the
//   previous controller stays, on the device and in the Workspace.
// - Apply (device in closed loop): SET_MPC of the previewed design, sent only by this button,
//   which says first what it will send and what the preview predicts; the device retunes
//   bumplessly. Revert re-sends the controller accepted before the current one and shows it
//   again; Undo steps back through the edits of the settings (and previews them, unsent).
// - After every accepted SET_MPC the device reports the gains it built (CONTROLLER_INFO); the
//   page compares them with the design it sent and shows match or mismatch. The status line
//   says which design the device runs.
// - Tune to spec (the "Tune to spec" tab): the operator's limits (overshoot, settling time,
//   sine RMS, peak duty, Δu); app::workflow::tuneToSpec searches the weights (and optionally
//   Np, Nc) on the model and the simulated rig in a worker thread, with progress, time left and
//   cancel; the trade-off (overshoot against settling time) and the candidates are shown, and
//   "Use selected" puts one into the settings (an edit: previewed, not sent).
//
// objectNames: settingsTabs, npSpin, ncSpin, tsLabel, rSpin, positionWeightSpin,
// speedWeightSpin, uMinSpin, uMaxSpin, duMinSpin, duMaxSpin, positionLimitsCheck, yMinSpin,
// yMaxSpin, estimatorCombo, controlPreviewCheck, uploadButton, applyButton, revertButton,
// undoButton, controlStatus, runningLabel, deviceCheckLabel, comparisonTable, gainsLabel,
// resultTabs, stepPlot, sinePlot, tradeOffPlot, candidateTable, useCandidateButton; the spec:
// specOvershootCheck/Spin, specSettlingCheck/Spin, specRmsCheck/Spin, specDutyCheck/Spin,
// specDuCheck/Spin, searchHorizonsCheck, tuneButton, cancelTuneButton, tuneProgress, tuneStatus.
#pragma once

#include <QJsonObject>
#include <QPointer>
#include <QTimer>
#include <QWidget>
#include <memory>
#include <vector>

#include "app/files/controller_file.hpp"
#include "app/link/device_link.hpp"
#include "app/runner/run_recorder.hpp"
#include "app/workflow/design_preview.hpp"
#include "app/workflow/tune_to_spec.hpp"

class QCheckBox;
class QComboBox;
class QCustomPlot;
class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QPushButton;
class QSettings;
class QSpinBox;
class QTableWidget;
class QTabWidget;

namespace motorlab::app {
class CommandSequence;
}

namespace motorlab::ui {

class LinkManager;
class PreviewWorker;
class ProgressEta;
class TuneWorker;
class Workspace;

class ControlPage : public QWidget {
  Q_OBJECT

 public:
  static constexpr int kPreviewDebounceMs = 250;

  ControlPage(LinkManager& links, Workspace& workspace, QWidget* parent = nullptr);
  ~ControlPage() override;

  // The settings the widgets hold, and setting them all at once (one undo step, previewed).
  protocol::SetMpc mpcSettings() const;
  // The combo's estimator as SET_ESTIMATOR, with the constants it needs from the Workspace
  // model's fits (app::workflow::configureEstimator); just the kind when they are missing (the
  // previews, design and upload then refuse it, saying which fit to make).
  protocol::SetEstimator estimatorSettings() const;
  void setSettings(const protocol::SetMpc& mpc, const protocol::SetEstimator& estimator);

  // The settings across runs of the program ("control/..." keys); restoring is not an edit.
  void saveSettings(QSettings& settings) const;
  void restoreSettings(const QSettings& settings);

  // Validates the settings and previews them now (no debounce); previewReady() follows. False
  // with the reason (naming the field) in *error and on the page; nothing is sent either way.
  bool design(QString* error = nullptr);
  // The preview shown is of the settings in the widgets at the device's control period (what
  // Upload and Apply send); false while an edit is being previewed.
  bool previewCurrent() const;
  // Sends the previewed design; deviceAnswered() follows. False (nothing sent) when the preview
  // is not current, there is no device, or the device runs closed loop (Apply is for that).
  bool upload(QString* error = nullptr);
  // While the device runs closed loop: SET_MPC of the previewed design. False (nothing sent)
  // when it is not running, the preview is not current, nothing changed, or the estimator
  // changed (that needs a stop and an upload).
  bool applyLive(QString* error = nullptr);
  // What Apply (or Upload, when idle) would send now, for people; empty when nothing would.
  QString pendingChange() const;
  // Re-sends the controller accepted before the current one (SET_MPC alone while the device
  // runs closed loop, the whole upload otherwise) and shows it again.
  void revert();
  // Puts the settings before the last edit back (previewed, not sent); false when none.
  bool undo();

  // The design shown (the last preview) and its metrics: {model_step, model_sine, device_step,
  // device_sine}, each app::workflow::trackingMetrics of that closed loop.
  const app::ControllerFile& designResult() const;
  QJsonObject previewResult() const;
  // The running design's preview (null before the device accepted one of ours).
  const app::workflow::DesignPreview* runningPreview() const;
  // The controllers the device accepted, oldest first; the last is on the device.
  int acceptedCount() const { return static_cast<int>(m_accepted.size()); }
  protocol::SetMpc acceptedMpc() const;
  bool isBusy() const { return m_sequence != nullptr; }
  // The last CONTROLLER_INFO against the design the device accepted: "matches" (bool),
  // "max_relative_difference" (largest gain difference over the largest gain), "horizons_match";
  // empty before the first report.
  QJsonObject deviceCheck() const { return m_deviceCheck; }
  QString statusText() const;
  QString runningText() const;

  // Tune to spec. The spec the tab's fields hold; start searches with it from the current
  // settings (false with the reason); tuneFinished() follows.
  app::workflow::TuneSpec tuneSpec() const;
  void setTuneSpec(const app::workflow::TuneSpec& spec);
  bool startTune(QString* error = nullptr);
  void cancelTune();
  bool isTuning() const;
  const app::workflow::TuneResult* tuneResult() const;
  // Puts candidate i (tuneResult()->candidates, best first) into the settings (an edit).
  bool useCandidate(int index);

 signals:
  // After an upload, a live apply or a revert: accepted, or the reason it was not.
  void deviceAnswered(bool accepted, const QString& message);
  // A preview of the current settings is shown (or failed, with the reason on the page).
  void previewReady(bool ok);
  void tuneFinished(bool ok);

 private:
  struct Settings {
    protocol::SetMpc mpc;
    protocol::SetEstimator estimator;
    bool operator==(const Settings&) const = default;
  };
  struct Accepted {
    Settings settings;
    std::shared_ptr<const app::workflow::DesignPreview> preview;  // what was sent
    QString how;                                                  // "uploaded", "applied live", ...
  };
  enum class Send { kUpload, kApply, kRevert };

  void buildUi();
  QWidget* buildDesignTab();
  QWidget* buildTuneTab();
  void onLinkChanged(app::DeviceLink* link);
  void onSettingEdited(QObject* source);
  void applyToWidgets(const Settings& s);
  Settings currentSettings() const { return {mpcSettings(), estimatorSettings()}; }
  bool deviceInClosedLoop() const;
  bool connected() const;
  double deviceTs() const;
  bool validate(const protocol::SetMpc& m, QString& error) const;
  // The Workspace's model at the device's control period, or the reason there is none.
  // The model SET_MODEL carries for the chosen estimator (the friction-aware fit's linear part
  // for friction), at the device's Ts; false with the reason (no model, a fit it needs missing).
  bool discreteModel(model::StateSpaceXd& out, QString& error) const;
  bool estimatorPlan(app::TrackPlan& plan, QString& error) const;
  void schedulePreview();
  void requestPreview();
  void onPreviewFinished(int id, bool ok);
  void showPreview();
  void showComparison();
  // Starts a command sequence sending `what`; false with error when it could not start.
  bool sendToDevice(Send what, const Accepted& design, QString& error);
  void onSequenceDone(bool ok, const QString& message);
  // The controller file in the session for what the device accepted: its relative path, or
  // empty (the reason on the page).
  QString saveController(const Accepted& design, const QString& summary);
  void onControllerInfo(const protocol::ControllerInfo& info);
  void setStatus(const QString& text, bool error);
  void updateButtons();
  void updateRunningLabel();
  void onTuneFinished(bool ok);
  void showTradeOff();

  LinkManager& m_links;
  Workspace& m_workspace;
  QPointer<app::DeviceLink> m_link;
  protocol::Mode m_deviceMode = protocol::Mode::kIdle;

  QTabWidget* m_settingsTabs = nullptr;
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
  QPushButton* m_uploadButton = nullptr;
  QPushButton* m_applyButton = nullptr;
  QPushButton* m_revertButton = nullptr;
  QPushButton* m_undoButton = nullptr;
  QLabel* m_status = nullptr;
  QLabel* m_running = nullptr;
  QLabel* m_deviceCheckLabel = nullptr;
  QTableWidget* m_comparison = nullptr;
  QLabel* m_gains = nullptr;
  QTabWidget* m_resultTabs = nullptr;
  QCustomPlot* m_stepPlot = nullptr;
  QCustomPlot* m_sinePlot = nullptr;
  QCustomPlot* m_tradeOffPlot = nullptr;
  QTableWidget* m_candidates = nullptr;
  QPushButton* m_useCandidate = nullptr;
  struct SpecField {
    QCheckBox* check = nullptr;
    QDoubleSpinBox* spin = nullptr;
  };
  SpecField m_specOvershoot, m_specSettling, m_specRms, m_specDuty, m_specDu;
  QCheckBox* m_searchHorizons = nullptr;
  QPushButton* m_tuneButton = nullptr;
  QPushButton* m_cancelTune = nullptr;
  QProgressBar* m_tuneProgress = nullptr;
  QLabel* m_tuneStatus = nullptr;

  PreviewWorker* m_previewWorker = nullptr;
  TuneWorker* m_tuneWorker = nullptr;
  std::unique_ptr<ProgressEta> m_tuneEta;
  QTimer m_previewTimer;  // the debounce of edits
  int m_previewId = 0;    // of the latest request
  Settings m_previewSettings;  // what the latest request previews
  double m_previewTs = 0;      // at which control period
  QString m_previewError;      // why the current settings cannot be previewed
  std::shared_ptr<const app::workflow::DesignPreview> m_shown;  // the preview on the page
  Settings m_shownSettings;
  double m_shownTs = 0;

  std::vector<Accepted> m_accepted;
  app::CommandSequence* m_sequence = nullptr;
  Send m_sending = Send::kUpload;
  Accepted m_inFlight;
  bool m_expectInfo = false;  // SET_MPC was ACKed: the next CONTROLLER_INFO is its
  QJsonObject m_deviceCheck;

  // Undo: the settings before each edit; edits of one widget in a row are one step.
  std::vector<Settings> m_undo;
  Settings m_lastSettings;
  QObject* m_lastEdited = nullptr;
  bool m_applying = false;  // the page itself is setting the widgets
};

}  // namespace motorlab::ui
