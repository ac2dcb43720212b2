// Identify page: fits the motor's state-space model from the session's experiments and judges it.
//
// - Data: estimation and validation recordings from the session (the combo boxes follow
//   Workspace::experiments() and experimentAdded: the first experiment becomes the estimation
//   data, the next the validation data) or from any CSV file; or one run split at a fraction
//   (estimation first, validation the rest). A file that does not parse is refused with the
//   reader's message, which names the line and column. Columns… chooses which of a file's
//   columns are time, inputs and outputs (ColumnRolesDialog); without a choice the file's
//   '# roles:' line, the model's names (validation) or a guess said in red decide.
// - Preprocessing (offsets removed from both sets; zero-phase smoothing [Hz], off by default and
//   shown as a share of the data's Nyquist frequency, and decimation, auto by default, shape the
//   estimation data only), order (default 4, or Auto with the criterion and the neighbouring
//   orders shown after the fit) with the singular values of the chosen subspace candidate,
//   method options (horizon, weighting, PEM refinement, integrator pin, iterations). These are
//   app::workflow::IdentifySettings, the same settings and pipeline as motorlab-cli identify.
// - Fit in a worker thread (IdentifyWorker) with a progress bar and Cancel; a cancelled or
//   failed fit leaves the model shown and the session's model as they were.
// - Beyond the linear fit (for the friction and current estimators): with "Friction-aware fit
//   and armature", the fit also runs app::workflow::identifyEstimatorFits on the estimation run
//   and the identification experiment's staircases (friction map, dead band; preselected by
//   their recordings' names), as motorlab-cli identify --friction-data does; a failure there
//   leaves the linear fit, with the reason shown.
// - Results: A, B, C, D, poles (s and z plane), the simulation fit [%] per output on the
//   estimation and the validation data (always on the unfiltered recordings) beside the
//   friction-aware fit's on the estimation data, its levels and dead band and the armature's
//   R, L, Ke (kept with the model: Accept saves them), measured vs model position and speed
//   (the paper's Figs 3-4) and the residuals.
// - Accept writes the model into the session (models/*.json, ident::writeModelJson) and makes
//   it the Workspace's model; Export writes JSON, an Octave/MATLAB script (.m) or a C header
//   (.h); Load reads a model JSON; "Paper model (Eq. 1)" loads the paper's identified model.
//
// Widgets by objectName: estimationCombo, estimationBrowseButton, estimationColumnsButton,
// validationCombo, validationBrowseButton, validationColumnsButton, splitCheck, splitFractionSpin,
// dataLabel, smoothSpin, smoothLabel, offsetCombo, decimateSpin, orderSpin, orderInfoLabel,
// horizonSpin, weightingCombo, pemCheck, integratorCheck, iterationsSpin, frictionBox,
// frictionCheck, frictionMapCombo, deadBandCombo, fitButton, cancelButton, fitProgress, fitStatus,
// fitTable, frictionLabel, modelLabel, acceptButton, exportButton, loadButton, paperButton,
// resultTabs, positionPlot, speedPlot, positionResidualPlot, speedResidualPlot, singularValuePlot,
// matricesText.
#pragma once

#include <QStringList>
#include <QVector>
#include <QWidget>
#include <memory>

class QCheckBox;
class QComboBox;
class QCustomPlot;
class QDoubleSpinBox;
class QLabel;
class QPlainTextEdit;
class QProgressBar;
class QPushButton;
class QSpinBox;
class QTableWidget;
class QTabWidget;

namespace motorlab::ident {
struct ModelFile;
}
namespace motorlab::app::workflow {
struct IdentifyOutcome;
}

namespace motorlab::ui {

class IdentifyWorker;
class ProgressEta;
class Workspace;
using IdentifyResult = app::workflow::IdentifyOutcome;

class IdentifyPage : public QWidget {
  Q_OBJECT

 public:
  explicit IdentifyPage(Workspace& workspace, QWidget* parent = nullptr);
  ~IdentifyPage() override;

  // Load a recording as the estimation / validation data (what choosing it in the combo does;
  // a file outside the session is added to the combo). False with the reader's message.
  bool setEstimationData(const QString& path, QString* error = nullptr);
  bool setValidationData(const QString& path, QString* error = nullptr);
  // What the Columns… dialog's OK does: reads the estimation / validation file again with these
  // columns (kept for that file while the page lives). False with the reason, the data and the
  // earlier choice unchanged.
  bool setDataColumns(bool estimation, const QString& time, const QStringList& inputs,
                      const QStringList& outputs, QString* error = nullptr);
  // Validate on the last (1 - fraction) of the estimation run instead; 0 = use the validation
  // data. fraction in [0.5, 0.95].
  void setSplitFraction(double fraction);

  // What Fit does: starts the fit in the worker thread. False with the reason (no data, a fit
  // already running). fitFinished follows a true return.
  bool startFit(QString* error = nullptr);
  // What Cancel does: the fit stops within one residual evaluation; fitFinished(false).
  void cancelFit();
  bool isFitting() const;

  // The shown model's simulation fit per output [%] on the validation / estimation data
  // (empty when there is no such data or no model).
  QVector<double> validationFit() const;
  QVector<double> estimationFit() const;
  // The shown model (null before the first fit or load).
  const ident::ModelFile* model() const;

  // What Accept does: writes the shown model into the session's models/ and makes it the
  // Workspace's model. The path written, or empty with the reason.
  QString acceptModel(QString* error = nullptr);
  // Writes the shown model: .json (model file), .m (Octave/MATLAB script) or .h (C header).
  bool exportModel(const QString& path, QString* error = nullptr);
  // Reads a model JSON, shows it and makes it the Workspace's model.
  bool loadModel(const QString& path, QString* error = nullptr);
  // The paper's model (Eq. 1) at Ts = 20 ms, written into the session and made the
  // Workspace's model.
  bool loadPaperModel(QString* error = nullptr);

  QString statusText() const;

 signals:
  void fitProgress(double fraction, const QString& text);
  void fitFinished(bool ok);

 private:
  struct Data;

  void buildUi();
  void rebuildDataChoices();
  void rebuildFrictionChoices();
  void onExperimentAdded(const QString& path);
  bool loadData(bool estimation, const QString& path, QString* error);
  void askColumns(bool estimation);  // the Columns… dialog
  void selectInCombo(QComboBox* combo, const QString& path);
  void onFitFinished(bool ok);
  // Shows a model: simulates it on the data chosen now, or takes the fit's own comparisons.
  void showModel(const ident::ModelFile& model, const QString& source, const IdentifyResult* fit);
  void showComparisons();
  void showSingularValues();
  void updateDataLabel();
  void updateSmoothingLabel();
  void updateButtons();
  void setStatus(const QString& text, bool warning);
  void setWorkspaceModel(const QString& path);
  void showSessionModelStatus();  // the Workspace's model is shown: say so and what is next

  Workspace& m_workspace;
  std::unique_ptr<Data> d;
  IdentifyWorker* m_worker = nullptr;
  std::unique_ptr<ProgressEta> m_eta;

  QComboBox* m_estimationCombo = nullptr;
  QPushButton* m_estimationBrowse = nullptr;
  QPushButton* m_estimationColumns = nullptr;
  QComboBox* m_validationCombo = nullptr;
  QPushButton* m_validationBrowse = nullptr;
  QPushButton* m_validationColumns = nullptr;
  QCheckBox* m_split = nullptr;
  QDoubleSpinBox* m_splitFraction = nullptr;
  QLabel* m_dataLabel = nullptr;
  QDoubleSpinBox* m_smooth = nullptr;
  QLabel* m_smoothLabel = nullptr;
  QComboBox* m_offsets = nullptr;
  QSpinBox* m_decimate = nullptr;
  QSpinBox* m_order = nullptr;
  QLabel* m_orderInfo = nullptr;
  QSpinBox* m_horizon = nullptr;
  QComboBox* m_weighting = nullptr;
  QCheckBox* m_pem = nullptr;
  QCheckBox* m_integrator = nullptr;
  QSpinBox* m_iterations = nullptr;
  QCheckBox* m_frictionCheck = nullptr;
  QComboBox* m_frictionMapCombo = nullptr;
  QComboBox* m_deadBandCombo = nullptr;
  QLabel* m_frictionLabel = nullptr;
  QPushButton* m_fitButton = nullptr;
  QPushButton* m_cancelButton = nullptr;
  QProgressBar* m_progress = nullptr;
  QLabel* m_status = nullptr;
  QTableWidget* m_fitTable = nullptr;
  QLabel* m_modelLabel = nullptr;
  QPushButton* m_acceptButton = nullptr;
  QPushButton* m_exportButton = nullptr;
  QPushButton* m_loadButton = nullptr;
  QPushButton* m_paperButton = nullptr;
  QTabWidget* m_tabs = nullptr;
  QCustomPlot* m_positionPlot = nullptr;
  QCustomPlot* m_speedPlot = nullptr;
  QCustomPlot* m_positionResidualPlot = nullptr;
  QCustomPlot* m_speedResidualPlot = nullptr;
  QCustomPlot* m_singularPlot = nullptr;
  QPlainTextEdit* m_matrices = nullptr;
  bool m_settingWorkspaceModel = false;  // our own setModel is not news to us
};

}  // namespace motorlab::ui
