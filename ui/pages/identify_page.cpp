#include "ui/pages/identify_page.hpp"

#include <qcustomplot.h>
#include <QCheckBox>
#include <QComboBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QFontDatabase>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPlainTextEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollArea>
#include <QSignalBlocker>
#include <QSpinBox>
#include <QTabWidget>
#include <QTableWidget>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "app/files/file_refusal.hpp"
#include "app/workflow/csv_columns.hpp"
#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"
#include "core/ident/preprocess.hpp"
#include "core/ident/subspace.hpp"
#include "core/model/analysis.hpp"
#include "core/model/paper_model.hpp"
#include "ui/pages/column_roles_dialog.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/identify_worker.hpp"
#include "ui/workflow/progress_eta.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

namespace {

// Okabe–Ito colours, as on the other pages.
using namespace series;  // the plots' colours (ui/scope/plot_palette.hpp)

QString text(const std::string& s) {
  return QString::fromStdString(s);
}

QCustomPlot* makePlot(QWidget* parent, const char* name, const QString& title,
                      const QString& xLabel, const QString& yLabel, const QString& tip) {
  auto* plot = new PalettePlot(parent);
  plot->setObjectName(QString::fromLatin1(name));
  plot->setToolTip(tip);
  plot->setMinimumHeight(160);
  plot->plotLayout()->insertRow(0);
  plot->plotLayout()->addElement(0, 0, new QCPTextElement(plot, title));
  plot->xAxis->setLabel(xLabel);
  plot->yAxis->setLabel(yLabel);
  putLegendAbove(*plot);
  plot->setInteractions(QCP::iRangeDrag | QCP::iRangeZoom);
  applyPlotPalette(*plot, parent->palette());  // again, now that the title exists
  return plot;
}

void setPlotTitle(QCustomPlot& plot, const QString& title) {
  if (auto* t = qobject_cast<QCPTextElement*>(plot.plotLayout()->element(0, 0))) t->setText(title);
}

QCPGraph* addGraph(QCustomPlot* plot, const QString& name, const QColor& color,
                   QCPAxis* valueAxis = nullptr) {
  QCPGraph* g = plot->addGraph(plot->xAxis, valueAxis ? valueAxis : plot->yAxis);
  g->setName(name);
  g->setPen(QPen(color, 0));
  return g;
}

QString formatMatrix(const char* name, const Eigen::MatrixXd& m) {
  QString out = QStringLiteral("%1 =\n").arg(QString::fromLatin1(name));
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    out += QStringLiteral("  ");
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      out += QStringLiteral("%1").arg(m(i, j), 12, 'g', 5);
    out += QLatin1Char('\n');
  }
  return out;
}

QString formatPoles(const Eigen::VectorXcd& p) {
  QStringList items;
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double re = p[i].real(), im = p[i].imag();
    if (std::abs(im) < 1e-12)
      items << QString::number(re, 'g', 5);
    else if (im > 0)
      items << QStringLiteral("%1 ± %2i").arg(re, 0, 'g', 5).arg(im, 0, 'g', 5);
  }
  return items.join(QStringLiteral(", "));
}

QString channelName(const std::vector<ident::Channel>& channels, std::size_t i, const char* dflt) {
  return i < channels.size() && !channels[i].name.empty() ? text(channels[i].name)
                                                          : QString::fromLatin1(dflt);
}

// The friction-aware fit and the armature's constants of a model, one line each.
QString frictionText(const ident::ModelFile& m) {
  QStringList lines;
  if (m.friction) {
    const auto& f = m.friction->friction;
    lines << QObject::tr("Friction: %1 % forward, %2 % backward, dead band %3 %")
                 .arg(f.levelPositive, 0, 'f', 2)
                 .arg(f.levelNegative, 0, 'f', 2)
                 .arg(f.deadBand, 0, 'f', 2);
  } else {
    lines << QObject::tr("No friction-aware fit (the friction and current estimators need one).");
  }
  if (m.armature) {
    lines << QObject::tr("Armature: R %1 Ω, L %2 mH, Ke %3 V per m/s")
                 .arg(m.armature->resistance, 0, 'g', 4)
                 .arg(m.armature->inductance * 1e3, 0, 'g', 3)
                 .arg(m.armature->back_emf, 0, 'g', 4);
  } else if (m.friction) {
    lines << QObject::tr("No armature constants (the current estimator needs R, L, Ke).");
  }
  return lines.join(QLatin1Char('\n'));
}

}  // namespace

struct IdentifyPage::Data {
  std::optional<ident::Dataset> estimation;
  std::optional<ident::Dataset> validation;
  QString estimationPath;
  QString validationPath;
  // What each loaded slot's columns are, and the operator's choice per file (Columns…); a file
  // without a choice is read by its '# roles:' line, the model's names or the guess.
  app::workflow::ColumnChoice estimationColumns, validationColumns;
  std::map<QString, ident::CsvOptions> chosenColumns;

  std::unique_ptr<ident::ModelFile> model;  // the shown model
  QString modelSource;
  std::optional<ident::Dataset> estData, valData;  // what the comparisons ran on
  std::optional<ident::Comparison> estCmp, valCmp;
  Eigen::VectorXd singularValues;  // of the last fit; empty for a loaded model
  QString singularNote;
};

IdentifyPage::IdentifyPage(Workspace& workspace, QWidget* parent)
    : QWidget(parent), m_workspace(workspace), d(std::make_unique<Data>()) {
  m_worker = new IdentifyWorker(this);
  buildUi();
  m_eta = std::make_unique<ProgressEta>(m_progress);
  connect(m_worker, &IdentifyWorker::progress, this, [this](double f, const QString& t) {
    m_eta->update(f);
    setStatus(tr("Fitting: %1").arg(t), false);
    emit fitProgress(f, t);
  });
  connect(m_worker, &IdentifyWorker::finished, this, &IdentifyPage::onFitFinished);
  connect(&m_workspace, &Workspace::experimentAdded, this, &IdentifyPage::onExperimentAdded);
  connect(&m_workspace, &Workspace::sessionChanged, this, &IdentifyPage::rebuildDataChoices);
  connect(&m_workspace, &Workspace::modelChanged, this, [this] {
    if (m_settingWorkspaceModel) return;
    if (const ident::ModelFile* m = m_workspace.model()) {
      d->singularValues.resize(0);
      showModel(*m, QFileInfo(m_workspace.modelPath()).fileName(), nullptr);
      showSessionModelStatus();
    }
    updateButtons();
  });
  rebuildDataChoices();
  if (const ident::ModelFile* m = m_workspace.model()) {
    showModel(*m, QFileInfo(m_workspace.modelPath()).fileName(), nullptr);
    showSessionModelStatus();
  }
  updateButtons();
}

void IdentifyPage::showSessionModelStatus() {
  const QVector<double> v = validationFit();
  setStatus(tr("The session's model %1 is in use%2. Next: the Control page; or Fit again.")
                .arg(m_workspace.relative(m_workspace.modelPath()),
                     v.size() >= 2 ? tr(" (validation fit %1 % position, %2 % speed)")
                                         .arg(v[0], 0, 'f', 1)
                                         .arg(v[1], 0, 'f', 1)
                                   : QString()),
            false);
}

IdentifyPage::~IdentifyPage() = default;  // m_worker (a child) cancels and waits

void IdentifyPage::buildUi() {
  auto* outer = new QHBoxLayout(this);

  // --- Left column (scrolls when the window is short) ----------------------------------------
  auto* scroll = new QScrollArea(this);
  scroll->setWidgetResizable(true);
  scroll->setFrameShape(QFrame::NoFrame);
  scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  auto* leftWidget = new QWidget(scroll);
  auto* left = new QVBoxLayout(leftWidget);
  left->setContentsMargins(0, 0, 0, 0);

  auto* dataBox = new QGroupBox(tr("Data"), leftWidget);
  auto* dataForm = new QFormLayout(dataBox);
  const auto dataRow = [&](QComboBox*& combo, QPushButton*& browse, QPushButton*& columns,
                           const char* comboName, const char* browseName, const char* columnsName,
                           const QString& tip) {
    combo = new QComboBox(dataBox);
    combo->setObjectName(QString::fromLatin1(comboName));
    combo->setToolTip(tip);
    combo->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
    combo->setMinimumContentsLength(18);
    browse = new QPushButton(tr("File…"), dataBox);
    browse->setObjectName(QString::fromLatin1(browseName));
    browse->setToolTip(tr("Choose a recording (CSV) outside the session's list"));
    columns = new QPushButton(tr("Columns…"), dataBox);
    columns->setObjectName(QString::fromLatin1(columnsName));
    columns->setToolTip(
        tr("Which of the file's columns are time, inputs and outputs (a file "
           "without a '# roles:' line is otherwise guessed)"));
    auto* row = new QHBoxLayout;
    row->addWidget(combo, 1);
    row->addWidget(browse);
    row->addWidget(columns);
    return row;
  };
  dataForm->addRow(tr("Estimation:"),
                   dataRow(m_estimationCombo, m_estimationBrowse, m_estimationColumns,
                           "estimationCombo", "estimationBrowseButton", "estimationColumnsButton",
                           tr("The recording the model is fitted on")));
  dataForm->addRow(tr("Validation:"),
                   dataRow(m_validationCombo, m_validationBrowse, m_validationColumns,
                           "validationCombo", "validationBrowseButton", "validationColumnsButton",
                           tr("Another recording the model is judged on (not fitted on)")));
  m_split = new QCheckBox(tr("Split the estimation run"), dataBox);
  m_split->setObjectName(QStringLiteral("splitCheck"));
  m_split->setToolTip(tr("Fit on the first part of the estimation run, validate on the rest"));
  m_splitFraction = new QDoubleSpinBox(dataBox);
  m_splitFraction->setObjectName(QStringLiteral("splitFractionSpin"));
  m_splitFraction->setRange(50, 95);
  m_splitFraction->setDecimals(0);
  m_splitFraction->setSuffix(tr(" % to fit"));
  m_splitFraction->setValue(70);
  m_splitFraction->setToolTip(tr("Share of the run [%] fitted on; the rest validates"));
  auto* splitRow = new QHBoxLayout;
  splitRow->addWidget(m_split);
  splitRow->addWidget(m_splitFraction);
  dataForm->addRow(QString(), splitRow);
  m_dataLabel = new QLabel(dataBox);
  m_dataLabel->setObjectName(QStringLiteral("dataLabel"));
  m_dataLabel->setWordWrap(true);
  m_dataLabel->setTextInteractionFlags(Qt::TextSelectableByMouse);
  dataForm->addRow(m_dataLabel);
  left->addWidget(dataBox);

  auto* prep = new QGroupBox(tr("Preprocessing"), leftWidget);
  auto* prepForm = new QFormLayout(prep);
  m_smooth = new QDoubleSpinBox(prep);
  m_smooth->setObjectName(QStringLiteral("smoothSpin"));
  m_smooth->setRange(0, 24.9);  // below the data's Nyquist frequency (updateDataLabel)
  m_smooth->setDecimals(1);
  m_smooth->setSuffix(QStringLiteral(" Hz"));
  m_smooth->setSpecialValueText(tr("off"));
  m_smooth->setValue(0.0);
  m_smooth->setToolTip(
      tr("Zero-phase low-pass cut-off [Hz] on the duty and both outputs alike before the fit "
         "(the paper smooths at 8 Hz of its 25 Hz Nyquist frequency); the fits are still judged "
         "on the raw data"));
  prepForm->addRow(tr("Smoothing:"), m_smooth);
  m_smoothLabel = new QLabel(prep);
  m_smoothLabel->setObjectName(QStringLiteral("smoothLabel"));
  m_smoothLabel->setWordWrap(true);
  prepForm->addRow(m_smoothLabel);
  m_offsets = new QComboBox(prep);
  m_offsets->setObjectName(QStringLiteral("offsetCombo"));
  m_offsets->addItem(tr("none"), static_cast<int>(IdentifySettings::Offsets::kNone));
  m_offsets->addItem(tr("estimate an input offset"),
                     static_cast<int>(IdentifySettings::Offsets::kEstimated));
  m_offsets->addItem(tr("start the outputs at 0"),
                     static_cast<int>(IdentifySettings::Offsets::kInitialOutputs));
  m_offsets->setToolTip(
      tr("Input offset: a constant duty [%] the model subtracts (a friction or load force), "
         "estimated with the dynamics and kept when the data show one (it must raise the fit "
         "by 5 points); every preview and simulation applies it. Outputs at 0: each run's "
         "position [m] and speed [m/s] start at zero. None: the data as recorded"));
  m_offsets->setCurrentIndex(m_offsets->findData(static_cast<int>(IdentifySettings{}.offsets)));
  prepForm->addRow(tr("Offsets:"), m_offsets);
  m_decimate = new QSpinBox(prep);
  m_decimate->setObjectName(QStringLiteral("decimateSpin"));
  m_decimate->setRange(0, 50);
  m_decimate->setPrefix(QStringLiteral("÷ "));
  m_decimate->setSpecialValueText(tr("auto"));
  m_decimate->setValue(0);
  m_decimate->setToolTip(
      tr("Fit the subspace start on every n-th sample after an anti-alias filter; auto chooses "
         "n from a first fit when the data are oversampled for the dynamics. The refinement "
         "always runs on the recorded data, and the model keeps the recorded sample time"));
  prepForm->addRow(tr("Decimate:"), m_decimate);
  left->addWidget(prep);

  auto* method = new QGroupBox(tr("Model and method"), leftWidget);
  auto* methodForm = new QFormLayout(method);
  m_order = new QSpinBox(method);
  m_order->setObjectName(QStringLiteral("orderSpin"));
  m_order->setRange(0, 10);
  m_order->setSpecialValueText(tr("Auto"));
  m_order->setValue(4);
  m_order->setToolTip(
      tr("Number of states (the paper's model has 4); Auto keeps an extra "
         "state only when it raises a fit by more than half a point on the "
         "subspace models; only the chosen order is refined"));
  methodForm->addRow(tr("Order:"), m_order);
  m_orderInfo = new QLabel(method);
  m_orderInfo->setObjectName(QStringLiteral("orderInfoLabel"));
  m_orderInfo->setWordWrap(true);
  m_orderInfo->setTextInteractionFlags(Qt::TextSelectableByMouse);
  methodForm->addRow(m_orderInfo);
  m_horizon = new QSpinBox(method);
  m_horizon->setObjectName(QStringLiteral("horizonSpin"));
  m_horizon->setRange(0, 50);
  m_horizon->setSpecialValueText(tr("auto (10, 20, 40)"));
  m_horizon->setToolTip(
      tr("Subspace block rows i [samples]; auto keeps the best of 10, 20 and 40 (at most 80 / "
         "(inputs + outputs)) by simulation fit"));
  methodForm->addRow(tr("Horizon:"), m_horizon);
  m_weighting = new QComboBox(method);
  m_weighting->setObjectName(QStringLiteral("weightingCombo"));
  m_weighting->addItem(tr("auto (best of MOESP, CVA)"), -1);
  m_weighting->addItem(QStringLiteral("MOESP"), static_cast<int>(ident::Weighting::kMoesp));
  m_weighting->addItem(QStringLiteral("CVA"), static_cast<int>(ident::Weighting::kCva));
  m_weighting->addItem(QStringLiteral("N4SID"), static_cast<int>(ident::Weighting::kN4sid));
  m_weighting->setToolTip(tr("Subspace weighting of the oblique projection"));
  methodForm->addRow(tr("Weighting:"), m_weighting);
  m_pem = new QCheckBox(tr("Refine by prediction error (PEM)"), method);
  m_pem->setObjectName(QStringLiteral("pemCheck"));
  m_pem->setChecked(true);
  m_pem->setToolTip(tr("Levenberg–Marquardt on the simulation error, like MATLAB's ssest"));
  methodForm->addRow(m_pem);
  m_integrator = new QCheckBox(tr("Pin the integrator at s = 0"), method);
  m_integrator->setObjectName(QStringLiteral("integratorCheck"));
  m_integrator->setToolTip(tr("Keep the pole nearest s = 0 an exact integrator during PEM"));
  methodForm->addRow(m_integrator);
  m_iterations = new QSpinBox(method);
  m_iterations->setObjectName(QStringLiteral("iterationsSpin"));
  m_iterations->setRange(1, 500);
  m_iterations->setValue(40);
  m_iterations->setToolTip(tr("Most PEM iterations"));
  methodForm->addRow(tr("Iterations:"), m_iterations);
  left->addWidget(method);

  auto* frictionBox = new QGroupBox(tr("Beyond the linear fit"), leftWidget);
  frictionBox->setObjectName(QStringLiteral("frictionBox"));
  auto* frictionForm = new QFormLayout(frictionBox);
  m_frictionCheck = new QCheckBox(tr("Friction-aware fit and armature"), frictionBox);
  m_frictionCheck->setObjectName(QStringLiteral("frictionCheck"));
  m_frictionCheck->setToolTip(
      tr("After the linear fit, fit the friction-aware model (Coulomb level per direction, dead "
         "band, its own linear part) and the armature's R, L, Ke from the estimation run and the "
         "identification experiment's staircases: what the friction and current estimators run "
         "on"));
  frictionForm->addRow(m_frictionCheck);
  m_frictionMapCombo = new QComboBox(frictionBox);
  m_frictionMapCombo->setObjectName(QStringLiteral("frictionMapCombo"));
  m_frictionMapCombo->setToolTip(
      tr("The slow pairs of levels alternating in sign to ±25 % (the Experiment page's "
         "identification preset, friction-map): the friction levels"));
  frictionForm->addRow(tr("Friction map:"), m_frictionMapCombo);
  m_deadBandCombo = new QComboBox(frictionBox);
  m_deadBandCombo->setObjectName(QStringLiteral("deadBandCombo"));
  m_deadBandCombo->setToolTip(
      tr("The fine alternating pairs to ±6 % (dead-band): the driver's dead band, from the "
         "current"));
  frictionForm->addRow(tr("Dead band:"), m_deadBandCombo);
  left->insertWidget(left->indexOf(dataBox) + 1, frictionBox);  // the data it needs, first

  auto* fit = new QGroupBox(tr("Fit"), this);
  auto* fitLayout = new QVBoxLayout(fit);
  auto* fitButtons = new QHBoxLayout;
  m_fitButton = new QPushButton(tr("Fit"), fit);
  m_fitButton->setObjectName(QStringLiteral("fitButton"));
  m_fitButton->setToolTip(tr("Fit the model in the background (Ctrl+F)"));
  m_fitButton->setShortcut(QKeySequence(Qt::CTRL | Qt::Key_F));
  m_cancelButton = new QPushButton(tr("Cancel"), fit);
  m_cancelButton->setObjectName(QStringLiteral("cancelButton"));
  m_cancelButton->setToolTip(tr("Stop the fit; the model shown stays"));
  fitButtons->addWidget(m_fitButton);
  fitButtons->addWidget(m_cancelButton);
  fitLayout->addLayout(fitButtons);
  m_progress = new QProgressBar(fit);
  m_progress->setObjectName(QStringLiteral("fitProgress"));
  m_progress->setRange(0, 1000);
  m_progress->setValue(0);
  m_progress->setFormat(QStringLiteral("%p %"));
  fitLayout->addWidget(m_progress);
  m_status = new QLabel(tr("Choose the data, then Fit."), fit);
  m_status->setObjectName(QStringLiteral("fitStatus"));
  m_status->setWordWrap(true);
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  fitLayout->addWidget(m_status);
  m_fitTable = new QTableWidget(2, 3, fit);
  m_fitTable->setObjectName(QStringLiteral("fitTable"));
  m_fitTable->setHorizontalHeaderLabels(
      {tr("estimation [%]"), tr("validation [%]"), tr("friction fit [%]")});
  m_fitTable->horizontalHeaderItem(2)->setToolTip(
      tr("The friction-aware fit's stick-logic simulation on the estimation data, beside the "
         "linear fit's"));
  m_fitTable->setVerticalHeaderLabels({tr("position"), tr("speed")});
  m_fitTable->setToolTip(
      tr("Simulation fit 100·(1 − ‖y − ŷ‖ / ‖y − mean y‖) [%] on the raw "
         "data; targets: position ≥ 95 %, speed ≥ 85 %"));
  m_fitTable->setEditTriggers(QAbstractItemView::NoEditTriggers);
  m_fitTable->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  m_fitTable->verticalHeader()->setSectionResizeMode(QHeaderView::Fixed);
  m_fitTable->setVerticalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  m_fitTable->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  m_fitTable->setFixedHeight(m_fitTable->horizontalHeader()->sizeHint().height() +
                             m_fitTable->verticalHeader()->length() + 2 * m_fitTable->frameWidth());
  fitLayout->addWidget(m_fitTable);
  m_frictionLabel = new QLabel(fit);
  m_frictionLabel->setObjectName(QStringLiteral("frictionLabel"));
  m_frictionLabel->setWordWrap(true);
  m_frictionLabel->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_frictionLabel->setToolTip(
      tr("The friction-aware fit (its stick-logic simulation on the estimation data, beside the "
         "linear fit) and the armature's constants, kept with the model"));
  fitLayout->addWidget(m_frictionLabel);

  auto* model = new QGroupBox(tr("Model"), this);
  auto* modelLayout = new QVBoxLayout(model);
  m_modelLabel = new QLabel(tr("No model yet."), model);
  m_modelLabel->setObjectName(QStringLiteral("modelLabel"));
  m_modelLabel->setWordWrap(true);
  modelLayout->addWidget(m_modelLabel);
  auto* modelButtons = new QGridLayout;
  m_acceptButton = new QPushButton(tr("Accept"), model);
  m_acceptButton->setObjectName(QStringLiteral("acceptButton"));
  m_acceptButton->setToolTip(
      tr("Save the shown model into the session (models/) and use it on the Control page"));
  m_exportButton = new QPushButton(tr("Export…"), model);
  m_exportButton->setObjectName(QStringLiteral("exportButton"));
  m_exportButton->setToolTip(
      tr("Write the shown model as JSON, an Octave/MATLAB script or a "
         "C header"));
  m_loadButton = new QPushButton(tr("Load…"), model);
  m_loadButton->setObjectName(QStringLiteral("loadButton"));
  m_loadButton->setToolTip(tr("Read a model JSON and use it"));
  m_paperButton = new QPushButton(tr("Paper model (Eq. 1)"), model);
  m_paperButton->setObjectName(QStringLiteral("paperButton"));
  m_paperButton->setToolTip(
      tr("The paper's identified 4-state model, duty [%] → position [m], "
         "speed [m/s]"));
  modelButtons->addWidget(m_acceptButton, 0, 0);
  modelButtons->addWidget(m_exportButton, 0, 1);
  modelButtons->addWidget(m_loadButton, 1, 0);
  modelButtons->addWidget(m_paperButton, 1, 1);
  modelLayout->addStretch(1);
  modelLayout->addLayout(modelButtons);
  left->addStretch(1);
  scroll->setWidget(leftWidget);
  scroll->setMinimumWidth(leftWidget->sizeHint().width() + 16);
  outer->addWidget(scroll, 0);

  // --- Right: fit and model actions above the results ----------------------------------------
  auto* right = new QVBoxLayout;
  auto* strip = new QHBoxLayout;
  strip->addWidget(fit, 3);
  strip->addWidget(model, 2);
  right->addLayout(strip);
  m_tabs = new QTabWidget(this);
  m_tabs->setObjectName(QStringLiteral("resultTabs"));
  auto* validation = new QWidget(m_tabs);
  auto* vLayout = new QVBoxLayout(validation);
  m_positionPlot =
      makePlot(validation, "positionPlot", tr("Position: measured vs model"), tr("time [s]"),
               tr("position [m]"), tr("Encoder position [m] and the model's simulated position"));
  addGraph(m_positionPlot, tr("measured"), kGreen)->setPen(seriesPen(SeriesKind::kEncoder));
  addGraph(m_positionPlot, tr("model"), kVermillion)->setPen(seriesPen(SeriesKind::kModel));
  m_speedPlot =
      makePlot(validation, "speedPlot", tr("Speed: measured vs model"), tr("time [s]"),
               tr("speed [m/s]"), tr("Encoder speed [m/s] and the model's simulated speed"));
  addGraph(m_speedPlot, tr("measured"), kGreen)->setPen(seriesPen(SeriesKind::kEncoder));
  addGraph(m_speedPlot, tr("model"), kVermillion)->setPen(seriesPen(SeriesKind::kModel));
  vLayout->addWidget(m_positionPlot);
  vLayout->addWidget(m_speedPlot);
  m_tabs->addTab(validation, tr("Measured vs model"));

  auto* residuals = new QWidget(m_tabs);
  auto* rLayout = new QVBoxLayout(residuals);
  m_positionResidualPlot = makePlot(
      residuals, "positionResidualPlot", tr("Position residual: measured − model"), tr("time [s]"),
      tr("residual [m]"), tr("Encoder position minus simulated position [m]"));
  addGraph(m_positionResidualPlot, tr("position"), kOrange)
      ->setPen(seriesPen(SeriesKind::kResidual));
  m_speedResidualPlot = makePlot(
      residuals, "speedResidualPlot", tr("Speed residual: measured − model"), tr("time [s]"),
      tr("residual [m/s]"), tr("Encoder speed minus simulated speed [m/s]"));
  addGraph(m_speedResidualPlot, tr("speed"), kVermillion)
      ->setPen(seriesPen(SeriesKind::kResidual, 1));
  rLayout->addWidget(m_positionResidualPlot);
  rLayout->addWidget(m_speedResidualPlot);
  m_tabs->addTab(residuals, tr("Residuals"));

  m_singularPlot = makePlot(m_tabs, "singularValuePlot", tr("Singular values"), tr("index"),
                            tr("singular value"),
                            tr("Singular values of the weighted projection, largest first: the "
                               "order is where they drop"));
  m_singularPlot->yAxis->setScaleType(QCPAxis::stLogarithmic);
  m_singularPlot->yAxis->setTicker(QSharedPointer<QCPAxisTickerLog>(new QCPAxisTickerLog));
  QCPGraph* sv = addGraph(m_singularPlot, tr("σ"), kBlue);
  sv->setLineStyle(QCPGraph::lsNone);
  sv->setScatterStyle(QCPScatterStyle(QCPScatterStyle::ssDisc, 7));
  m_tabs->addTab(m_singularPlot, tr("Singular values"));

  m_matrices = new QPlainTextEdit(m_tabs);
  m_matrices->setObjectName(QStringLiteral("matricesText"));
  m_matrices->setReadOnly(true);
  m_matrices->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
  m_matrices->setToolTip(
      tr("Continuous-time A, B, C, D (duty [%] in; position [m], speed "
         "[m/s] out) and the poles"));
  m_tabs->addTab(m_matrices, tr("Matrices and poles"));
  right->addWidget(m_tabs, 1);
  outer->addLayout(right, 1);

  // --- Wiring -----------------------------------------------------------------------------
  connect(m_estimationCombo, qOverload<int>(&QComboBox::activated), this,
          [this](int i) { loadData(true, m_estimationCombo->itemData(i).toString(), nullptr); });
  connect(m_validationCombo, qOverload<int>(&QComboBox::activated), this,
          [this](int i) { loadData(false, m_validationCombo->itemData(i).toString(), nullptr); });
  const auto browse = [this](bool estimation) {
    const QString path = QFileDialog::getOpenFileName(
        this, estimation ? tr("Estimation data") : tr("Validation data"),
        m_workspace.hasSession() ? m_workspace.session().root() : QString(),
        tr("Recordings (*.csv);;All files (*)"));
    if (!path.isEmpty()) loadData(estimation, path, nullptr);
  };
  connect(m_estimationBrowse, &QPushButton::clicked, this, [browse] { browse(true); });
  connect(m_estimationColumns, &QPushButton::clicked, this, [this] { askColumns(true); });
  connect(m_validationColumns, &QPushButton::clicked, this, [this] { askColumns(false); });
  connect(m_validationBrowse, &QPushButton::clicked, this, [browse] { browse(false); });
  connect(m_split, &QCheckBox::toggled, this, [this] {
    updateButtons();
    updateDataLabel();
    if (d->model) showModel(*d->model, d->modelSource, nullptr);
  });
  connect(m_splitFraction, qOverload<double>(&QDoubleSpinBox::valueChanged), this, [this] {
    updateDataLabel();
    if (d->model && m_split->isChecked()) showModel(*d->model, d->modelSource, nullptr);
  });
  connect(m_smooth, qOverload<double>(&QDoubleSpinBox::valueChanged), this,
          [this] { updateSmoothingLabel(); });
  connect(m_fitButton, &QPushButton::clicked, this, [this] { startFit(); });
  connect(m_cancelButton, &QPushButton::clicked, this, &IdentifyPage::cancelFit);
  connect(m_acceptButton, &QPushButton::clicked, this, [this] { acceptModel(); });
  connect(m_paperButton, &QPushButton::clicked, this, [this] { loadPaperModel(); });
  connect(m_loadButton, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getOpenFileName(
        this, tr("Load model"), m_workspace.hasSession() ? m_workspace.session().root() : QString(),
        tr("Model files (*.json);;All files (*)"));
    if (!path.isEmpty()) loadModel(path);
  });
  connect(m_exportButton, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getSaveFileName(
        this, tr("Export model"),
        m_workspace.hasSession() ? m_workspace.session().root() : QString(),
        tr("Model JSON (*.json);;Octave/MATLAB script (*.m);;C header (*.h)"));
    if (!path.isEmpty()) exportModel(path);
  });
}

// --- Data ------------------------------------------------------------------------------------

namespace {

// The identification experiment's staircases, by their recordings' names (the Experiment
// page's preset names them friction-map-*.csv and dead-band-*.csv).
bool isStaircase(const QString& path, const char* stem) {
  return QFileInfo(path).fileName().startsWith(QLatin1String(stem));
}
bool isStaircase(const QString& path) {
  return isStaircase(path, "friction-map") || isStaircase(path, "dead-band");
}

}  // namespace

void IdentifyPage::rebuildFrictionChoices() {
  const QStringList exps = m_workspace.experiments();
  const std::pair<QComboBox*, const char*> combos[] = {{m_frictionMapCombo, "friction-map"},
                                                       {m_deadBandCombo, "dead-band"}};
  for (const auto& [c, stem] : combos) {
    const QString was = c->currentData().toString();
    const QSignalBlocker block(c);
    c->clear();
    c->addItem(tr("(none)"), QString());
    QString latest;
    for (const QString& path : exps) {
      c->addItem(QFileInfo(path).fileName(), path);
      c->setItemData(c->count() - 1, path, Qt::ToolTipRole);
      if (isStaircase(path, stem)) latest = path;
    }
    const int keep = was.isEmpty() ? -1 : c->findData(was);
    c->setCurrentIndex(keep >= 0 ? keep : std::max(0, c->findData(latest)));
  }
  // The staircases recorded: the fit that needs them is on.
  if (m_frictionMapCombo->currentIndex() > 0) m_frictionCheck->setChecked(true);
}

void IdentifyPage::rebuildDataChoices() {
  rebuildFrictionChoices();
  for (QComboBox* c : {m_estimationCombo, m_validationCombo}) {
    const QSignalBlocker block(c);
    c->clear();
    c->addItem(tr("(none)"), QString());
    for (const QString& path : m_workspace.experiments()) {
      c->addItem(QFileInfo(path).fileName(), path);
      c->setItemData(c->count() - 1, path, Qt::ToolTipRole);
    }
  }
  QStringList exps = m_workspace.experiments();
  // Keep what is loaded if it is still there; otherwise the first two experiments that are not
  // the friction fit's staircases.
  if (d->estimation && !exps.contains(d->estimationPath)) d->estimation.reset();
  if (d->validation && !exps.contains(d->validationPath)) d->validation.reset();
  exps.erase(
      std::remove_if(exps.begin(), exps.end(), [](const QString& p) { return isStaircase(p); }),
      exps.end());
  if (!d->estimation && !exps.isEmpty()) loadData(true, exps[0], nullptr);
  if (!d->validation && exps.size() > 1) loadData(false, exps[1], nullptr);
  selectInCombo(m_estimationCombo, d->estimation ? d->estimationPath : QString());
  selectInCombo(m_validationCombo, d->validation ? d->validationPath : QString());
  updateDataLabel();
  updateButtons();
}

void IdentifyPage::onExperimentAdded(const QString& path) {
  for (QComboBox* c : {m_estimationCombo, m_validationCombo}) {
    if (c->findData(path) >= 0) continue;
    c->addItem(QFileInfo(path).fileName(), path);
    c->setItemData(c->count() - 1, path, Qt::ToolTipRole);
  }
  rebuildFrictionChoices();
  if (isStaircase(path)) return;
  if (!d->estimation)
    loadData(true, path, nullptr);
  else if (!d->validation && path != d->estimationPath)
    loadData(false, path, nullptr);
}

void IdentifyPage::selectInCombo(QComboBox* combo, const QString& path) {
  const QSignalBlocker block(combo);
  int i = combo->findData(path);
  if (i < 0) {
    combo->addItem(QFileInfo(path).fileName(), path);
    combo->setItemData(combo->count() - 1, path, Qt::ToolTipRole);
    i = combo->count() - 1;
  }
  combo->setCurrentIndex(i);
}

bool IdentifyPage::setEstimationData(const QString& path, QString* error) {
  return loadData(true, path, error);
}
bool IdentifyPage::setValidationData(const QString& path, QString* error) {
  return loadData(false, path, error);
}

bool IdentifyPage::loadData(bool estimation, const QString& path, QString* error) {
  std::optional<ident::Dataset>& slot = estimation ? d->estimation : d->validation;
  QString& slotPath = estimation ? d->estimationPath : d->validationPath;
  QComboBox* combo = estimation ? m_estimationCombo : m_validationCombo;
  const QString role = estimation ? tr("Estimation data") : tr("Validation data");
  if (path.isEmpty()) {  // "(none)"
    slot.reset();
    slotPath.clear();
    selectInCombo(combo, QString());
    updateDataLabel();
    updateButtons();
    return true;
  }
  // Validation data by the model's own channel names where the file has them, as validate does.
  app::workflow::ColumnChoice columns;
  QString why;
  const auto chosen = d->chosenColumns.find(path);
  if (!app::workflow::chooseColumns(
          path, chosen != d->chosenColumns.end() ? chosen->second : ident::CsvOptions{},
          estimation ? nullptr : d->model.get(), columns, why)) {
    const QString message =
        tr("%1 refused: %2").arg(role, app::fileRefusal(path, why.toStdString()));
    selectInCombo(combo, slot ? slotPath : QString());
    setStatus(message, true);
    if (error) *error = message;
    return false;
  }
  auto loaded = ident::readCsv(path.toStdString(), columns.options);
  if (!loaded.ok()) {
    // What was loaded stays: a mistaken pick costs the operator nothing.
    const QString message =
        tr("%1 refused: %2").arg(role, app::fileRefusal(path, loaded.error().message));
    selectInCombo(combo, slot ? slotPath : QString());
    setStatus(message, true);
    if (error) *error = message;
    return false;
  }
  // A guess of which column is which, over more than three columns, is said in red: the fit's
  // failure would otherwise blame the input's excitation. What the reader assumed is said too.
  const bool doubtful = columns.source == app::workflow::ColumnSource::kGuessed &&
                        loaded.value().nu() + loaded.value().ny() > 2;
  // Columns chosen with Columns… are said too, which replaces the guess's red line.
  if (doubtful || !loaded.value().reading_notes.empty() ||
      columns.source == app::workflow::ColumnSource::kGiven) {
    setStatus(tr("%1: %2%3")
                  .arg(role,
                       app::workflow::describeColumns(QFileInfo(path).fileName(), loaded.value(),
                                                      columns),
                       doubtful ? tr(". If that is not what the file holds, choose them with "
                                     "Columns… (or give the file a '# roles:' line).")
                                : QString()),
              doubtful);
  }
  slot = std::move(loaded.value());
  slotPath = path;
  (estimation ? d->estimationColumns : d->validationColumns) = columns;
  selectInCombo(combo, path);
  updateDataLabel();
  updateButtons();
  if (d->model) showModel(*d->model, d->modelSource, nullptr);  // judge it on the new data
  return true;
}

bool IdentifyPage::setDataColumns(bool estimation, const QString& time, const QStringList& inputs,
                                  const QStringList& outputs, QString* error) {
  const QString path = estimation ? d->estimationPath : d->validationPath;
  const auto fail = [&](const QString& why) {
    setStatus(why, true);
    if (error) *error = why;
    return false;
  };
  if (path.isEmpty()) return fail(tr("Choose the data before its columns."));
  if (time.isEmpty() || inputs.isEmpty() || outputs.isEmpty())
    return fail(tr("Columns of %1: a time column, an input and an output are needed.")
                    .arg(QFileInfo(path).fileName()));
  ident::CsvOptions wanted;
  wanted.time_column = time.toStdString();
  for (const QString& c : inputs) wanted.input_columns.push_back(c.toStdString());
  for (const QString& c : outputs) wanted.output_columns.push_back(c.toStdString());
  // Tried before it is kept: a choice the reader refuses leaves the data and the choice as
  // they were (loadData says why).
  const auto before = d->chosenColumns.find(path);
  const std::optional<ident::CsvOptions> previous =
      before != d->chosenColumns.end() ? std::optional(before->second) : std::nullopt;
  d->chosenColumns[path] = wanted;
  if (loadData(estimation, path, error)) return true;
  if (previous) {
    d->chosenColumns[path] = *previous;
  } else {
    d->chosenColumns.erase(path);
  }
  return false;
}

void IdentifyPage::askColumns(bool estimation) {
  const QString path = estimation ? d->estimationPath : d->validationPath;
  const std::optional<ident::Dataset>& shown = estimation ? d->estimation : d->validation;
  if (path.isEmpty() || !shown) return;
  QStringList columns;
  QString why;
  if (!app::workflow::readColumnNames(path, columns, why)) {
    setStatus(tr("Columns: %1").arg(why), true);
    return;
  }
  QStringList inputs, outputs;
  for (const ident::Channel& c : shown->inputs) inputs << QString::fromStdString(c.name);
  for (const ident::Channel& c : shown->outputs) outputs << QString::fromStdString(c.name);
  ColumnRolesDialog dialog(QFileInfo(path).fileName(), columns,
                           (estimation ? d->estimationColumns : d->validationColumns).timeColumn,
                           inputs, outputs, this);
  dialog.setObjectName(QStringLiteral("columnRolesDialog"));
  if (dialog.exec() != QDialog::Accepted) return;
  setDataColumns(estimation, dialog.timeColumn(), dialog.inputColumns(), dialog.outputColumns(),
                 nullptr);
}

void IdentifyPage::setSplitFraction(double fraction) {
  if (fraction <= 0) {
    m_split->setChecked(false);
    return;
  }
  m_splitFraction->setValue(fraction * 100.0);
  m_split->setChecked(true);
}

void IdentifyPage::updateDataLabel() {
  const auto describe = [](const std::optional<ident::Dataset>& ds, const QString& path) {
    if (!ds) return tr("none");
    QStringList in, out;
    for (const ident::Channel& c : ds->inputs) in << QString::fromStdString(c.name);
    for (const ident::Channel& c : ds->outputs) out << QString::fromStdString(c.name);
    return tr("%1: %2 samples (%3 s at Ts %4 s), %5 → %6")
        .arg(QFileInfo(path).fileName())
        .arg(ds->size())
        .arg(static_cast<double>(ds->size()) * ds->ts)
        .arg(ds->ts)
        .arg(in.join(QStringLiteral(", ")), out.join(QStringLiteral(", ")));
  };
  QString t = tr("Estimation — %1.").arg(describe(d->estimation, d->estimationPath));
  if (m_split->isChecked()) {
    t += tr(" Validation — the last %1 % of the estimation run.")
             .arg(100.0 - m_splitFraction->value());
  } else {
    t += tr(" Validation — %1.").arg(describe(d->validation, d->validationPath));
  }
  m_dataLabel->setText(t);
  updateSmoothingLabel();
}

void IdentifyPage::updateSmoothingLabel() {
  // The cut-off is absolute [Hz]; what it does depends on the data's rate, so say it.
  if (!d->estimation) {
    m_smoothLabel->setText(
        tr("Off by default; a cut-off is shown against the data's Nyquist "
           "frequency once data are chosen."));
    return;
  }
  const double nyquist = 0.5 / d->estimation->ts;
  m_smooth->setMaximum(std::floor(10.0 * nyquist * 0.95) / 10.0);
  if (m_smooth->value() <= 0) {
    m_smoothLabel->setText(tr("No smoothing: the fit sees the recorded data (Nyquist %1 Hz).")
                               .arg(nyquist, 0, 'g', 4));
  } else {
    m_smoothLabel->setText(tr("Inputs and outputs low-passed alike at %1 % of the Nyquist "
                              "frequency (%2 Hz) before the fit.")
                               .arg(100.0 * m_smooth->value() / nyquist, 0, 'f', 0)
                               .arg(nyquist, 0, 'g', 4));
  }
}

// --- Fitting ---------------------------------------------------------------------------------

bool IdentifyPage::startFit(QString* error) {
  const auto fail = [&](const QString& message) {
    setStatus(message, true);
    if (error) *error = message;
    return false;
  };
  if (isFitting()) return fail(tr("A fit is already running."));
  if (!d->estimation) return fail(tr("Choose the estimation data first."));
  IdentifyRequest r;
  if (m_split->isChecked()) {
    const Eigen::Index n = d->estimation->size();
    const auto k = static_cast<Eigen::Index>(
        std::lround(static_cast<double>(n) * m_splitFraction->value() / 100.0));
    auto head = ident::trim(*d->estimation, 0, k);
    auto tail = ident::trim(*d->estimation, k, n);
    if (!head.ok() || !tail.ok())
      return fail(tr("Cannot split the run: %1")
                      .arg(text(head.ok() ? tail.error().message : head.error().message)));
    r.estimation = std::move(head.value());
    r.validation = std::move(tail.value());
  } else {
    r.estimation = *d->estimation;
    if (d->validation) r.validation = *d->validation;
  }
  if (m_frictionCheck->isChecked()) {
    const QString map = m_frictionMapCombo->currentData().toString();
    if (map.isEmpty())
      return fail(
          tr("The friction-aware fit needs the friction map: record the identification "
             "experiment's friction-map run on the Experiment page and choose it, or "
             "untick the friction-aware fit."));
    r.frictionRecordings << d->estimationPath << map;
    const QString deadBand = m_deadBandCombo->currentData().toString();
    if (!deadBand.isEmpty()) r.frictionRecordings << deadBand;
  }
  IdentifySettings& s = r.settings;
  s.order = m_order->value();
  s.smoothHz = m_smooth->value();
  s.offsets = static_cast<IdentifySettings::Offsets>(m_offsets->currentData().toInt());
  s.decimation = m_decimate->value();
  s.horizon = m_horizon->value();
  s.weighting = m_weighting->currentData().toInt();
  s.refine = m_pem->isChecked();
  s.pinIntegrator = m_integrator->isChecked();
  s.maxIterations = m_iterations->value();
  if (!m_worker->start(std::move(r))) return fail(tr("A fit is already running."));
  m_eta->start();
  m_workspace.log(
      tr("Identify: fitting %1 on %2%3")
          .arg(s.order > 0 ? tr("order %1").arg(s.order) : tr("the selected order"),
               m_workspace.relative(d->estimationPath),
               m_split->isChecked() ? tr(" (split)")
               : d->validation
                   ? tr(", validating on %1").arg(m_workspace.relative(d->validationPath))
                   : QString()));
  setStatus(s.order > 0 ? tr("Fitting order %1…").arg(s.order) : tr("Fitting, order selected…"),
            false);
  updateButtons();
  return true;
}

void IdentifyPage::cancelFit() {
  if (!isFitting()) return;
  m_worker->cancel();
  setStatus(tr("Cancelling…"), false);
}

bool IdentifyPage::isFitting() const {
  return m_worker->isRunning();
}

void IdentifyPage::onFitFinished(bool ok) {
  updateButtons();
  if (!ok) {
    m_eta->finish(m_worker->wasCancelled() ? tr("cancelled") : tr("failed"), false);
    if (m_worker->wasCancelled()) {
      setStatus(tr("Fit cancelled; the model shown and the session's model are unchanged."), false);
      m_workspace.log(tr("Identify: fit cancelled"));
    } else {
      setStatus(tr("Fit failed: %1").arg(m_worker->errorString()), true);
      m_workspace.log(LogLevel::kWarning,
                      tr("Identify: fit failed: %1").arg(m_worker->errorString()));
    }
    emit fitFinished(false);
    return;
  }
  m_eta->finish(tr("done"), true);
  const IdentifyResult& r = m_worker->result();
  d->singularValues = r.fit.subspace.singular_values;
  d->singularNote = tr("horizon %1, %2")
                        .arg(r.fit.horizon)
                        .arg(QString::fromLatin1(ident::weightingName(r.fit.weighting)));
  // The order decision with its neighbours, and the decimation (what describeIdentification
  // prints first for motorlab-cli --verbose).
  QStringList decided;
  for (const QString& line : app::workflow::describeIdentification(r)) {
    if (line.startsWith(QStringLiteral("candidate"))) break;
    decided << line.trimmed();
  }
  m_orderInfo->setText(decided.join(QLatin1Char('\n')));
  showModel(r.model, tr("fit, not accepted yet"), &r);
  // Per output by the model's own names: a rig may measure position alone, or other channels.
  const auto perOutput = [&](const auto& fits) {
    QStringList parts;
    for (int i = 0; i < static_cast<int>(fits.size()); ++i) {
      const QString name = i < static_cast<int>(r.model.outputs.size())
                               ? QString::fromStdString(r.model.outputs[i].name)
                               : tr("output %1").arg(i + 1);
      parts << tr("%1 % %2").arg(fits[i], 0, 'f', 2).arg(name);
    }
    return parts.join(QStringLiteral(", "));
  };
  const QVector<double> v = validationFit();
  const QString figures =
      !v.isEmpty() ? tr("validation fit %1").arg(perOutput(v))
                   : tr("no validation data; estimation fit %1").arg(perOutput(r.estimation.fit));
  const QStringList& notes = m_worker->frictionNotes();
  setStatus(tr("Fitted order %1 in %2 s (%3, %4 PEM iterations): %5.%6 Next: Accept to use it "
               "on the Control page.")
                .arg(r.model.continuous.nx())
                .arg(r.seconds, 0, 'f', 2)
                .arg(d->singularNote)
                .arg(r.fit.pem.iterations)
                .arg(figures)
                .arg(notes.isEmpty() ? QString()
                                     : QStringLiteral(" ") + notes.join(QStringLiteral("; ")) +
                                           QLatin1Char('.')),
            !notes.isEmpty());
  for (const QString& n : notes) m_workspace.log(LogLevel::kWarning, tr("Identify: %1").arg(n));
  if (r.model.friction)
    m_workspace.log(
        tr("Identify: %1")
            .arg(frictionText(r.model).replace(QLatin1Char('\n'), QStringLiteral("; "))));
  m_workspace.log(tr("Identify: fitted order %1 in %2 s: %3 (not accepted yet)")
                      .arg(r.model.continuous.nx())
                      .arg(r.seconds, 0, 'f', 2)
                      .arg(figures));
  emit fitFinished(true);
}

// --- Showing a model ---------------------------------------------------------------------------

void IdentifyPage::showModel(const ident::ModelFile& model, const QString& source,
                             const IdentifyResult* fit) {
  if (d->model.get() != &model) d->model = std::make_unique<ident::ModelFile>(model);
  d->modelSource = source;
  d->estData.reset();
  d->valData.reset();
  d->estCmp.reset();
  d->valCmp.reset();
  QStringList problems;
  if (fit != nullptr) {
    d->estData = fit->estimationData;
    d->estCmp = fit->estimation;
    if (fit->validationData.size() > 0) {
      d->valData = fit->validationData;
      d->valCmp = fit->validation;
    }
  } else {
    // Judge it on the data chosen now, as the fit would (split or separate run).
    std::optional<ident::Dataset> est = d->estimation, val = d->validation;
    if (m_split->isChecked() && est) {
      const Eigen::Index n = est->size();
      const auto k = static_cast<Eigen::Index>(
          std::lround(static_cast<double>(n) * m_splitFraction->value() / 100.0));
      auto head = ident::trim(*est, 0, k);
      auto tail = ident::trim(*est, k, n);
      est.reset();
      val.reset();
      if (head.ok()) est = std::move(head.value());
      if (tail.ok()) val = std::move(tail.value());
    }
    // A model that carries its input offset subtracts it itself (compareModel).
    app::workflow::removeOffsets(
        static_cast<IdentifySettings::Offsets>(m_offsets->currentData().toInt()),
        est ? &*est : nullptr, val ? &*val : nullptr);
    if (est) {
      auto c = app::workflow::compareModel(*d->model, *est);
      if (c.ok()) {
        d->estData = std::move(est);
        d->estCmp = std::move(c.value());
      } else {
        problems << tr("on the estimation data: %1").arg(text(c.error().message));
      }
    }
    if (val) {
      auto c = app::workflow::compareModel(*d->model, *val);
      if (c.ok()) {
        d->valData = std::move(val);
        d->valCmp = std::move(c.value());
      } else {
        problems << tr("on the validation data: %1").arg(text(c.error().message));
      }
    }
  }

  // Fit table.
  const auto cell = [](const std::optional<ident::Comparison>& c, int row) {
    if (!c || row >= c->fit.size()) return QStringLiteral("—");
    if (c->diverged) return tr("diverged");
    return QString::number(c->fit[row], 'f', 2);
  };
  const ident::ModelFriction* friction = d->model->friction ? &*d->model->friction : nullptr;
  for (int row = 0; row < 2; ++row) {
    m_fitTable->setItem(row, 0, new QTableWidgetItem(cell(d->estCmp, row)));
    m_fitTable->setItem(row, 1, new QTableWidgetItem(cell(d->valCmp, row)));
    m_fitTable->setItem(row, 2,
                        new QTableWidgetItem(friction && row < friction->fit.size()
                                                 ? QString::number(friction->fit[row], 'f', 2)
                                                 : QStringLiteral("—")));
  }
  m_frictionLabel->setText(frictionText(*d->model));

  // Matrices and poles.
  const model::StateSpaceXd& c = d->model->continuous;
  QString m = tr("Continuous time (input %1; outputs %2)\n%3\n\n")
                  .arg(channelName(d->model->inputs, 0, "u"),
                       QStringLiteral("%1, %2").arg(channelName(d->model->outputs, 0, "y1"),
                                                    channelName(d->model->outputs, 1, "y2")),
                       text(d->model->method));
  m += formatMatrix("A", c.A) + formatMatrix("B", c.B) + formatMatrix("C", c.C) +
       formatMatrix("D", c.D);
  m += tr("\nPoles, s-plane [1/s]: %1\n").arg(formatPoles(model::poles(c)));
  if (const auto dm = d->model->discrete(); dm.ok())
    m += tr("Poles, z-plane at Ts = %1 s: %2\n")
             .arg(d->model->ts)
             .arg(formatPoles(model::poles(dm.value())));
  m_matrices->setPlainText(m);

  QString label =
      tr("Shown: order %1 — %2.").arg(c.nx()).arg(source.isEmpty() ? tr("unsaved") : source);
  if (m_workspace.model() != nullptr)
    label +=
        tr(" Session model: %1.")
            .arg(
                m_workspace.modelPath().isEmpty()
                    ? tr("(unsaved)")
                    : QDir(m_workspace.session().root()).relativeFilePath(m_workspace.modelPath()));
  m_modelLabel->setText(label);
  if (!problems.isEmpty())
    setStatus(tr("The model cannot be simulated %1").arg(problems.join(QStringLiteral("; "))),
              true);
  showComparisons();
  showSingularValues();
  updateButtons();
}

void IdentifyPage::showComparisons() {
  // The paper's Figs 3-4 are on the validation data; without it, the estimation data.
  const bool useVal = d->valData && d->valCmp;
  const std::optional<ident::Dataset>& ds = useVal ? d->valData : d->estData;
  const std::optional<ident::Comparison>& cmp = useVal ? d->valCmp : d->estCmp;
  for (QCustomPlot* p : {m_positionPlot, m_speedPlot, m_positionResidualPlot, m_speedResidualPlot})
    for (int g = 0; g < p->graphCount(); ++g) p->graph(g)->data()->clear();
  const QString which = useVal ? tr("validation") : tr("estimation");
  if (ds && cmp && ds->ny() >= 1 && cmp->yhat.rows() == ds->ny()) {
    const Eigen::Index n = ds->size();
    QVector<double> t(n);
    for (Eigen::Index k = 0; k < n; ++k) t[k] = ds->time[k];
    QCustomPlot* plots[] = {m_positionPlot, m_speedPlot};
    QCustomPlot* residualPlots[] = {m_positionResidualPlot, m_speedResidualPlot};
    for (int o = 0; o < std::min(2, ds->ny()); ++o) {
      QVector<double> y(n), yhat(n), e(n);
      for (Eigen::Index k = 0; k < n; ++k) {
        y[k] = ds->y(o, k);
        yhat[k] = cmp->yhat(o, k);
        e[k] = y[k] - yhat[k];
      }
      plots[o]->graph(0)->setData(t, y, true);
      plots[o]->graph(1)->setData(t, yhat, true);
      plots[o]->graph(1)->setName(tr("model (%1 fit %2 %)").arg(which).arg(cmp->fit[o], 0, 'f', 1));
      residualPlots[o]->graph(0)->setData(t, e, true);
      // Another rig's channels (a file chosen by hand) are titled by their own names, the
      // session's position and speed as the paper's figures.
      const ident::Channel& channel = ds->outputs[static_cast<size_t>(o)];
      const bool paper = channel.name == (o == 0 ? "position" : "speed");
      const QString name = QString::fromStdString(channel.name);
      const QString unit = paper ? (o == 0 ? QStringLiteral("m") : QStringLiteral("m/s"))
                                 : QString::fromStdString(channel.unit);
      const QString title = paper ? (o == 0 ? tr("Position") : tr("Speed")) : name;
      setPlotTitle(*plots[o], tr("%1: measured vs model").arg(title));
      plots[o]->yAxis->setLabel(unit.isEmpty() ? name : tr("%1 [%2]").arg(name, unit));
      setPlotTitle(*residualPlots[o], tr("%1 residual: measured − model").arg(title));
      residualPlots[o]->yAxis->setLabel(unit.isEmpty() ? tr("residual")
                                                       : tr("residual [%1]").arg(unit));
    }
  }
  // A model of one output has no second pair of plots.
  const bool second = !ds || !cmp || ds->ny() >= 2;
  m_speedPlot->setVisible(second);
  m_speedResidualPlot->setVisible(second);
  for (QCustomPlot* p :
       {m_positionPlot, m_speedPlot, m_positionResidualPlot, m_speedResidualPlot}) {
    p->rescaleAxes();
    p->replot();
  }
}

void IdentifyPage::showSingularValues() {
  m_singularPlot->clearItems();
  QCPGraph* g = m_singularPlot->graph(0);
  g->data()->clear();
  auto* title = qobject_cast<QCPTextElement*>(m_singularPlot->plotLayout()->element(0, 0));
  if (d->singularValues.size() == 0) {
    if (title) title->setText(tr("Singular values (shown after a fit)"));
    m_singularPlot->replot();
    return;
  }
  QVector<double> x, y;
  for (Eigen::Index i = 0; i < d->singularValues.size(); ++i) {
    if (!(d->singularValues[i] > 0)) continue;  // a log axis cannot show zero
    x << static_cast<double>(i + 1);
    y << d->singularValues[i];
  }
  g->setData(x, y, true);
  const int order = d->model ? d->model->continuous.nx() : 0;
  auto* cut = new QCPItemStraightLine(m_singularPlot);
  cut->point1->setCoords(order + 0.5, 1);
  cut->point2->setCoords(order + 0.5, 2);
  cut->setPen(QPen(kVermillion, 0, Qt::DashLine));
  if (title) title->setText(tr("Singular values (%1): order %2").arg(d->singularNote).arg(order));
  m_singularPlot->rescaleAxes();
  m_singularPlot->xAxis->setRange(0.5, x.isEmpty() ? 1.5 : x.last() + 0.5);
  m_singularPlot->replot();
}

QVector<double> IdentifyPage::validationFit() const {
  QVector<double> out;
  if (d->valCmp)
    for (Eigen::Index i = 0; i < d->valCmp->fit.size(); ++i) out << d->valCmp->fit[i];
  return out;
}

QVector<double> IdentifyPage::estimationFit() const {
  QVector<double> out;
  if (d->estCmp)
    for (Eigen::Index i = 0; i < d->estCmp->fit.size(); ++i) out << d->estCmp->fit[i];
  return out;
}

const ident::ModelFile* IdentifyPage::model() const {
  return d->model.get();
}

// --- Saving and loading -----------------------------------------------------------------------

void IdentifyPage::setWorkspaceModel(const QString& path) {
  m_settingWorkspaceModel = true;
  m_workspace.setModel(*d->model, path);
  m_settingWorkspaceModel = false;
}

QString IdentifyPage::acceptModel(QString* error) {
  const auto fail = [&](const QString& message) {
    setStatus(message, true);
    if (error) *error = message;
    return QString();
  };
  if (!d->model) return fail(tr("No model to accept: fit or load one first."));
  QString why;
  if (!m_workspace.ensureSession(why)) return fail(tr("No session to save into: %1").arg(why));
  ident::ModelFile m = *d->model;
  // The file carries the figures it was judged by on this page.
  if (d->estCmp) m.fit_estimation = d->estCmp->fit;
  if (d->valCmp) m.fit_validation = d->valCmp->fit;
  const QString path = m_workspace.newPath(
      QStringLiteral("model"), QStringLiteral("model-order%1").arg(m.continuous.nx()), "json");
  if (path.isEmpty()) return fail(tr("Cannot create a model file in the session folder."));
  if (const ident::Error e = ident::writeModelJson(m, path.toStdString()); e.code != ErrorCode::kOk)
    return fail(tr("Cannot write %1: %2").arg(path, text(e.message)));
  QString summary = tr("order %1").arg(m.continuous.nx());
  if (m.fit_validation.size() >= 2)
    summary += tr(", validation fit %1 % / %2 %")
                   .arg(m.fit_validation[0], 0, 'f', 2)
                   .arg(m.fit_validation[1], 0, 'f', 2);
  if (!m_workspace.addFile(QStringLiteral("model"), path, summary, why))
    return fail(tr("Wrote %1 but cannot add it to the session: %2").arg(path, why));
  *d->model = m;
  setWorkspaceModel(path);
  const QString rel = QDir(m_workspace.session().root()).relativeFilePath(path);
  d->modelSource = rel;
  showModel(*d->model, rel, nullptr);
  setStatus(tr("Accepted: %1 is the session's model. Next: design the controller on the Control "
               "page.")
                .arg(rel),
            false);
  m_workspace.log(tr("Identify: accepted the model (%1) → %2").arg(summary, rel));
  return path;
}

bool IdentifyPage::exportModel(const QString& path, QString* error) {
  const auto fail = [&](const QString& message) {
    setStatus(message, true);
    if (error) *error = message;
    return false;
  };
  if (!d->model) return fail(tr("No model to export: fit or load one first."));
  const QString suffix = QFileInfo(path).suffix().toLower();
  if (suffix == QLatin1String("json")) {
    if (const ident::Error e = ident::writeModelJson(*d->model, path.toStdString());
        e.code != ErrorCode::kOk)
      return fail(tr("Cannot write %1: %2").arg(path, text(e.message)));
  } else if (suffix == QLatin1String("m") || suffix == QLatin1String("h")) {
    const auto content = suffix == QLatin1String("m") ? ident::exportOctave(*d->model)
                                                      : ident::exportCHeader(*d->model);
    if (!content.ok()) return fail(tr("Cannot export: %1").arg(text(content.error().message)));
    QFile f(path);
    if (!f.open(QIODevice::WriteOnly | QIODevice::Truncate | QIODevice::Text) ||
        f.write(QByteArray::fromStdString(content.value())) < 0)
      return fail(tr("Cannot write %1: %2").arg(path, f.errorString()));
  } else {
    return fail(tr("Unknown export format '.%1': use .json (model file), .m (Octave/MATLAB) or "
                   ".h (C header)")
                    .arg(suffix));
  }
  setStatus(tr("Exported the model to %1.").arg(path), false);
  m_workspace.log(tr("Identify: exported the model to %1").arg(path));
  return true;
}

bool IdentifyPage::loadModel(const QString& path, QString* error) {
  const auto m = ident::readModelJson(path.toStdString());
  if (!m.ok()) {
    const QString message =
        tr("Cannot load the model %1").arg(app::fileRefusal(path, m.error().message));
    setStatus(message, true);
    if (error) *error = message;
    return false;
  }
  d->model = std::make_unique<ident::ModelFile>(m.value());
  d->singularValues.resize(0);
  setWorkspaceModel(path);
  showModel(*d->model, QFileInfo(path).fileName(), nullptr);
  setStatus(tr("Loaded %1; it is the session's model. Next: the Control page.").arg(path), false);
  m_workspace.log(tr("Identify: loaded the model %1").arg(path));
  return true;
}

bool IdentifyPage::loadPaperModel(QString* error) {
  const auto fail = [&](const QString& message) {
    setStatus(message, true);
    if (error) *error = message;
    return false;
  };
  ident::ModelFile m;
  m.continuous = model::paperModel<model::StateSpaceXd>();
  m.ts = 0.02;  // the device's control period
  m.inputs = {{"duty", "%"}};
  m.outputs = {{"position", "m"}, {"speed", "m/s"}};
  m.method = "the paper's identified model (Eq. 1)";
  QString why;
  if (!m_workspace.ensureSession(why)) return fail(tr("No session to save into: %1").arg(why));
  const QString path =
      m_workspace.newPath(QStringLiteral("model"), QStringLiteral("paper-eq1"), "json");
  if (path.isEmpty()) return fail(tr("Cannot create a model file in the session folder."));
  if (const ident::Error e = ident::writeModelJson(m, path.toStdString()); e.code != ErrorCode::kOk)
    return fail(tr("Cannot write %1: %2").arg(path, text(e.message)));
  if (!m_workspace.addFile(QStringLiteral("model"), path, tr("the paper's model (Eq. 1)"), why))
    return fail(tr("Wrote %1 but cannot add it to the session: %2").arg(path, why));
  const QString rel = QDir(m_workspace.session().root()).relativeFilePath(path);
  d->model = std::make_unique<ident::ModelFile>(m);
  d->singularValues.resize(0);
  setWorkspaceModel(path);
  showModel(*d->model, rel, nullptr);
  setStatus(tr("Loaded the paper's model (Eq. 1) as %1; it is the session's model.").arg(rel),
            false);
  m_workspace.log(tr("Identify: the paper's model (Eq. 1) → %1").arg(rel));
  return true;
}

// --- State -----------------------------------------------------------------------------------

void IdentifyPage::updateButtons() {
  const bool fitting = isFitting();
  enableFor(m_fitButton, fitting ? tr("a fit is running")
                         : !d->estimation.has_value()
                             ? tr("no estimation data: record an experiment or choose a file")
                             : QString());
  enableFor(m_cancelButton, fitting ? QString() : tr("no fit is running"));
  const bool split = m_split->isChecked();
  m_validationCombo->setEnabled(!split && !fitting);
  m_validationBrowse->setEnabled(!split && !fitting);
  enableFor(m_estimationColumns, fitting                      ? tr("a fit is running")
                                 : !d->estimation.has_value() ? tr("no estimation data loaded")
                                                              : QString());
  enableFor(m_validationColumns, fitting ? tr("a fit is running")
                                 : split ? tr("the validation data are the estimation run's end")
                                 : !d->validation.has_value() ? tr("no validation data loaded")
                                                              : QString());
  m_splitFraction->setEnabled(split && !fitting);
  for (QWidget* w : std::initializer_list<QWidget*>{
           m_estimationCombo, m_estimationBrowse, m_split, m_smooth, m_offsets, m_decimate, m_order,
           m_horizon, m_weighting, m_pem, m_integrator, m_iterations, m_loadButton, m_paperButton})
    w->setEnabled(!fitting);
  m_integrator->setEnabled(!fitting && m_pem->isChecked());
  enableFor(m_acceptButton, fitting               ? tr("a fit is running")
                            : d->model == nullptr ? tr("no model shown: fit or load one first")
                                                  : QString());
  enableFor(m_exportButton,
            d->model == nullptr ? tr("no model shown: fit or load one first") : QString());
}

void IdentifyPage::setStatus(const QString& t, bool warning) {
  m_status->setText(t);
  QPalette pal = palette();
  if (warning) pal.setColor(QPalette::WindowText, kVermillion);
  m_status->setPalette(pal);
}

QString IdentifyPage::statusText() const {
  return m_status->text();
}

}  // namespace motorlab::ui
