#include "ui/pages/control_page.hpp"

#include <qcustomplot.h>
#include <QCheckBox>
#include <QComboBox>
#include <QDateTime>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QJsonArray>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QSettings>
#include <QSpinBox>
#include <QTabWidget>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "app/link/control_period.hpp"
#include "app/runner/run_recorder.hpp"
#include "app/workflow/estimator_fits.hpp"
#include "core/ident/model_file.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/estimator_names.hpp"
#include "core/protocol/model_frame.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/protocol_text.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/design_worker.hpp"
#include "ui/workflow/progress_eta.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

namespace wf = app::workflow;

namespace {

// The label on the page of the field a check refused (empty for one the page does not show).
QString fieldLabel(const protocol::FieldError& e, const protocol::SetMpc& m) {
  switch (e.field) {
    case protocol::Field::kNp:
    case protocol::Field::kNc:
      return {};  // labelled with the field's own name
    case protocol::Field::kRWeight:
      return ControlPage::tr("R on Δu");
    case protocol::Field::kOutputWeight:
      return m.outputWeight[0] == e.value && e.value < 0.0f ? ControlPage::tr("position weight")
             : m.outputWeight[1] == e.value && e.value < 0.0f ? ControlPage::tr("speed weight")
                                                               : ControlPage::tr("position and speed weights");
    case protocol::Field::kUMin:
      return ControlPage::tr("lowest duty");
    case protocol::Field::kUMax:
      return ControlPage::tr("highest duty");
    case protocol::Field::kDuMin:
      return ControlPage::tr("largest Δu down");
    case protocol::Field::kDuMax:
      return ControlPage::tr("largest Δu up");
    case protocol::Field::kYMin:
      return ControlPage::tr("lowest position");
    case protocol::Field::kYMax:
      return ControlPage::tr("highest position");
    default:
      return {};
  }
}

constexpr float kSpeedBound = 1000.0f;  // [m/s] the speed's side of "position limits only"
// The preview plots' graphs, in drawing order (the running design's prediction underneath).
enum PreviewGraph { kRunningGraph, kReferenceGraph, kModelGraph, kEncoderGraph, kEstimateGraph };
// The comparison table's rows.
enum Row { kOvershootRow, kSettlingRow, kFinalErrorRow, kSineRmsRow, kPeakDutyRow, kSolveRow, kRows };

QString vectorText(const std::vector<double>& a) {
  QStringList parts;
  for (double v : a) parts << QString::number(v, 'g', 4);
  return QStringLiteral("[%1]").arg(parts.join(QStringLiteral(", ")));
}

QString number(double v) {
  return QString::number(v, 'g', 4);
}

QDoubleSpinBox* makeSpin(const char* name, double lo, double hi, double value, int decimals,
                         double step, const QString& suffix, const QString& tip) {
  auto* s = new QDoubleSpinBox;
  s->setObjectName(QString::fromLatin1(name));
  s->setRange(lo, hi);
  s->setDecimals(decimals);
  s->setSingleStep(step);
  s->setValue(value);
  s->setSuffix(suffix);
  s->setToolTip(tip);
  s->setKeyboardTracking(false);  // one edit per typed number, not per keystroke
  return s;
}

// One cell of the comparison table from a preview run's metrics ("—" when it did not run).
QString cell(const QJsonObject& m, Row row, double within) {
  if (m.isEmpty()) return QStringLiteral("—");
  switch (row) {
    case kOvershootRow:
      return QString::number(std::max(0.0, m["overshoot_percent"].toDouble()), 'f', 1);
    case kSettlingRow: {
      const double s = m["settling_time_s"].toDouble(-1);
      return s < 0 ? QObject::tr("not within %1 s").arg(within) : QString::number(s, 'f', 2);
    }
    case kFinalErrorRow:
      return QString::number(m["final_error_m"].toDouble(), 'f', 3);
    case kSineRmsRow:
      return QString::number(m["rms_error_m"].toDouble(), 'f', 3);
    default:
      return {};
  }
}

}  // namespace

ControlPage::ControlPage(LinkManager& links, Workspace& workspace, QWidget* parent)
    : QWidget(parent), m_links(links), m_workspace(workspace) {
  qRegisterMetaType<motorlab::protocol::Telemetry>();
  m_previewWorker = new PreviewWorker(this);
  m_tuneWorker = new TuneWorker(this);
  buildUi();
  m_tuneEta = std::make_unique<ProgressEta>(m_tuneProgress);
  m_previewTimer.setSingleShot(true);
  m_previewTimer.setInterval(kPreviewDebounceMs);
  connect(&m_previewTimer, &QTimer::timeout, this, &ControlPage::requestPreview);
  connect(m_previewWorker, &PreviewWorker::finished, this, &ControlPage::onPreviewFinished);
  connect(m_tuneWorker, &TuneWorker::progress, this,
          [this](double f, const QString& what) { m_tuneEta->update(f, what); });
  connect(m_tuneWorker, &TuneWorker::finished, this, &ControlPage::onTuneFinished);
  connect(&links, &LinkManager::linkChanged, this, &ControlPage::onLinkChanged);
  connect(&workspace, &Workspace::controllerChanged, this, [this] {
    // A session opened elsewhere brings its controller; our own acceptances are already shown.
    if (!m_workspace.hasController() || m_applying || m_sequence != nullptr) return;
    const Settings saved{m_workspace.controller(), m_workspace.estimator()};
    if (saved == currentSettings()) return;
    applyToWidgets(saved);
    m_lastSettings = saved;
    m_lastEdited = nullptr;
    setStatus(tr("The session's controller is in the settings (Np %1, Nc %2, R %3); it is on no "
                 "device until Upload.")
                  .arg(saved.mpc.np)
                  .arg(saved.mpc.nc)
                  .arg(number(saved.mpc.rWeight)),
              false);
    schedulePreview();
  });
  connect(&workspace, &Workspace::modelChanged, this, [this] {
    m_shown.reset();
    showPreview();
    schedulePreview();
  });
  onLinkChanged(links.link());
  m_lastSettings = currentSettings();
  schedulePreview();
}

ControlPage::~ControlPage() = default;

// --- Layout ----------------------------------------------------------------------------------

QWidget* ControlPage::buildDesignTab() {
  auto* tab = new QWidget;
  auto* column = new QVBoxLayout(tab);
  column->setContentsMargins(4, 4, 4, 4);

  auto* horizons = new QGroupBox(tr("Horizons and weights"), tab);
  auto* hf = new QFormLayout(horizons);
  m_np = new QSpinBox;
  m_np->setObjectName(QStringLiteral("npSpin"));
  m_np->setRange(0, 255);
  m_np->setValue(30);
  m_np->setKeyboardTracking(false);
  m_np->setToolTip(
      tr("Prediction horizon Np [samples]; the paper uses 30 (0.6 s at 20 ms). "
         "The device's maximum is in its HELLO_ACK (Connect page)."));
  m_nc = new QSpinBox;
  m_nc->setObjectName(QStringLiteral("ncSpin"));
  m_nc->setRange(0, 255);
  m_nc->setValue(4);
  m_nc->setKeyboardTracking(false);
  m_nc->setToolTip(tr("Control horizon Nc [samples], 1..Np; the paper uses 4."));
  auto* horizonRow = new QHBoxLayout;
  horizonRow->addWidget(m_np);
  horizonRow->addWidget(new QLabel(tr("Nc")));
  horizonRow->addWidget(m_nc);
  m_ts = new QLabel;
  m_ts->setObjectName(QStringLiteral("tsLabel"));
  m_ts->setToolTip(
      tr("Sample time Ts [s]: the device's control period (HELLO_ACK); the model "
         "is discretised at it."));
  m_r = makeSpin("rSpin", -1000, 1e6, 0.1, 4, 0.01, QString(),
                 tr("R: weight on the duty moves ΔU [1/%²], > 0; the paper uses 0.1."));
  m_wPos = makeSpin("positionWeightSpin", -1000, 1e6, 1.0, 3, 0.1, QString(),
                    tr("Weight on the position error [1/m²], >= 0."));
  m_wSpeed = makeSpin("speedWeightSpin", -1000, 1e6, 0.0, 3, 0.1, QString(),
                      tr("Weight on the speed [s²/m²], >= 0 (0 in the paper)."));
  hf->addRow(tr("Np"), horizonRow);
  hf->addRow(tr("Ts"), m_ts);
  hf->addRow(tr("R (on Δu)"), m_r);
  hf->addRow(tr("Position weight"), m_wPos);
  hf->addRow(tr("Speed weight"), m_wSpeed);
  column->addWidget(horizons);

  auto* limits = new QGroupBox(tr("Limits"), tab);
  auto* lf = new QFormLayout(limits);
  m_uMin = makeSpin("uMinSpin", -200, 200, -100, 1, 5, tr(" %"), tr("Lowest duty [%], >= -100."));
  m_uMax = makeSpin("uMaxSpin", -200, 200, 100, 1, 5, tr(" %"), tr("Highest duty [%], <= 100."));
  m_duMin = makeSpin("duMinSpin", -200, 200, -100, 1, 1, QString(),
                     tr("Largest duty decrease per sample [%/sample], < 0."));
  m_duMax = makeSpin("duMaxSpin", -200, 200, 100, 1, 1, QString(),
                     tr("Largest duty increase per sample [%/sample], > 0."));
  m_posLimits = new QCheckBox(tr("Position"));
  m_posLimits->setObjectName(QStringLiteral("positionLimitsCheck"));
  m_posLimits->setToolTip(tr("Constrain the predicted position to [min, max] [m]."));
  m_yMin = makeSpin("yMinSpin", -1000, 1000, -5, 2, 0.1, tr(" m"), tr("Lowest position [m]."));
  m_yMax = makeSpin("yMaxSpin", -1000, 1000, 5, 2, 0.1, tr(" m"), tr("Highest position [m]."));
  const auto range = [](QWidget* lo, QWidget* hi) {
    auto* row = new QHBoxLayout;
    row->addWidget(lo, 1);
    row->addWidget(new QLabel(QStringLiteral("…")));
    row->addWidget(hi, 1);
    return row;
  };
  lf->addRow(tr("Duty [%]"), range(m_uMin, m_uMax));
  lf->addRow(tr("Δu [%/sample]"), range(m_duMin, m_duMax));
  lf->addRow(m_posLimits, range(m_yMin, m_yMax));
  column->addWidget(limits);

  auto* options = new QGroupBox(tr("Estimator and reference"), tab);
  auto* of = new QFormLayout(options);
  m_estimator = new QComboBox;
  m_estimator->setObjectName(QStringLiteral("estimatorCombo"));
  for (const protocol::EstimatorName& e : protocol::kEstimatorNames) {
    m_estimator->addItem(QString::fromLatin1(e.name), static_cast<int>(e.kind));
    m_estimator->setItemData(m_estimator->count() - 1, tr(e.description), Qt::ToolTipRole);
  }
  m_estimator->setToolTip(
      tr("The state estimate the MPC runs on (SET_ESTIMATOR). sensorless is the paper's; "
         "friction and current run on the model's friction-aware fit (current also on its "
         "armature constants), which the Identify page fits with \"Friction-aware fit and "
         "armature\"; kalman is corrected by the encoder."));
  m_preview = new QCheckBox(tr("Reference preview"));
  m_preview->setObjectName(QStringLiteral("controlPreviewCheck"));
  m_preview->setToolTip(tr("Use the future reference r(k+1..k+Np) instead of holding r(k)."));
  of->addRow(tr("Estimator"), m_estimator);
  of->addRow(m_preview);
  column->addWidget(options);
  column->addStretch(1);
  return tab;
}

QWidget* ControlPage::buildTuneTab() {
  auto* tab = new QWidget;
  auto* column = new QVBoxLayout(tab);
  column->setContentsMargins(4, 4, 4, 4);
  auto* intro = new QLabel(
      tr("State what the closed loop must do on a 2 m step and a 2 m, 10 s sine. The search "
         "tries R and the speed weight (and Np, Nc if asked) on the model, then the best on the "
         "simulated rig with the chosen estimator, judged by the encoder."),
      tab);
  intro->setWordWrap(true);
  column->addWidget(intro);
  auto* box = new QGroupBox(tr("Limits"), tab);
  auto* form = new QGridLayout(box);
  const auto field = [&](SpecField& f, const char* name, const QString& label, double lo,
                         double hi, double value, int decimals, const QString& suffix, bool on,
                         const QString& tip) {
    const int row = form->rowCount();
    f.check = new QCheckBox(label, box);
    f.check->setObjectName(QStringLiteral("spec%1Check").arg(QLatin1String(name)));
    f.check->setChecked(on);
    f.spin = makeSpin("", lo, hi, value, decimals, value / 10, suffix, tip);
    f.spin->setObjectName(QStringLiteral("spec%1Spin").arg(QLatin1String(name)));
    f.spin->setEnabled(on);
    f.check->setToolTip(tip);
    connect(f.check, &QCheckBox::toggled, f.spin, &QWidget::setEnabled);
    connect(f.check, &QCheckBox::toggled, this, &ControlPage::updateButtons);
    form->addWidget(f.check, row, 0);
    form->addWidget(f.spin, row, 1);
  };
  field(m_specOvershoot, "Overshoot", tr("Step overshoot ≤"), 0, 1000, 10, 1, tr(" %"), true,
        tr("Largest overshoot of the 2 m step [% of the step]"));
  field(m_specSettling, "Settling", tr("Settling time ≤"), 0.02, 3600, 3, 2, tr(" s"), true,
        tr("2 % settling time of the 2 m step [s]"));
  field(m_specRms, "Rms", tr("Sine RMS error ≤"), 0.001, 100, 0.03, 3, tr(" m"), true,
        tr("RMS error of the encoder against the 2 m, 10 s sine over its second period [m]"));
  field(m_specDuty, "Duty", tr("Peak duty ≤"), 1, 100, 100, 0, tr(" %"), false,
        tr("Largest |duty| in either run [%]"));
  field(m_specDu, "Du", tr("Δu limit"), 0.1, 200, 10, 1, tr(" %/sample"), false,
        tr("Largest duty move per sample [%/sample], imposed as the design's Δu constraint"));
  column->addWidget(box);
  m_searchHorizons = new QCheckBox(tr("Search Np and Nc too (slower)"), tab);
  m_searchHorizons->setObjectName(QStringLiteral("searchHorizonsCheck"));
  m_searchHorizons->setToolTip(tr("Np in 20, 30, 40, 50 and Nc in 2, 4, 6 (within the device's "
                                  "limits) besides R and the speed weight"));
  column->addWidget(m_searchHorizons);
  auto* buttons = new QHBoxLayout;
  m_tuneButton = new QPushButton(tr("Search"), tab);
  m_tuneButton->setObjectName(QStringLiteral("tuneButton"));
  m_tuneButton->setToolTip(tr("Search the weights that meet these limits (nothing is sent)"));
  m_cancelTune = new QPushButton(tr("Cancel"), tab);
  m_cancelTune->setObjectName(QStringLiteral("cancelTuneButton"));
  m_cancelTune->setToolTip(tr("Stop the search; what was scored so far is not shown"));
  buttons->addWidget(m_tuneButton);
  buttons->addWidget(m_cancelTune);
  column->addLayout(buttons);
  m_tuneProgress = new QProgressBar(tab);
  m_tuneProgress->setObjectName(QStringLiteral("tuneProgress"));
  m_tuneProgress->setRange(0, 1000);
  m_tuneProgress->setValue(0);
  m_tuneProgress->setFormat(QStringLiteral("%p %"));
  column->addWidget(m_tuneProgress);
  m_tuneStatus = new QLabel(tr("The trade-off appears beside the previews when the search ends."),
                            tab);
  m_tuneStatus->setObjectName(QStringLiteral("tuneStatus"));
  m_tuneStatus->setWordWrap(true);
  m_tuneStatus->setTextInteractionFlags(Qt::TextSelectableByMouse);
  column->addWidget(m_tuneStatus);
  column->addStretch(1);
  connect(m_tuneButton, &QPushButton::clicked, this, [this] { startTune(); });
  connect(m_cancelTune, &QPushButton::clicked, this, &ControlPage::cancelTune);
  return tab;
}

void ControlPage::buildUi() {
  auto* root = new QHBoxLayout(this);
  root->setContentsMargins(0, 0, 0, 0);
  m_settingsTabs = new QTabWidget(this);
  m_settingsTabs->setObjectName(QStringLiteral("settingsTabs"));
  m_settingsTabs->addTab(buildDesignTab(), tr("Design"));
  m_settingsTabs->addTab(buildTuneTab(), tr("Tune to spec"));
  m_settingsTabs->setFixedWidth(std::max(320, fontMetrics().averageCharWidth() * 48));
  root->addWidget(m_settingsTabs, 0);

  auto* right = new QVBoxLayout;
  root->addLayout(right, 1);
  auto* buttons = new QHBoxLayout;
  m_uploadButton = new QPushButton(tr("&Upload"));
  m_uploadButton->setObjectName(QStringLiteral("uploadButton"));
  m_uploadButton->setToolTip(tr("Send the previewed design: SET_MODEL, SET_MPC and SET_ESTIMATOR "
                                "(the device stopped)."));
  m_applyButton = new QPushButton(tr("&Apply to the running motor"));
  m_applyButton->setObjectName(QStringLiteral("applyButton"));
  m_applyButton->setToolTip(tr("Send the previewed weights and limits as SET_MPC to the "
                               "controller running now; the device retunes without a bump."));
  m_revertButton = new QPushButton(tr("&Revert to last good"));
  m_revertButton->setObjectName(QStringLiteral("revertButton"));
  m_revertButton->setToolTip(
      tr("Re-send the controller the device accepted before the current one."));
  m_undoButton = new QPushButton(tr("Undo edit"));
  m_undoButton->setObjectName(QStringLiteral("undoButton"));
  m_undoButton->setShortcut(QKeySequence::Undo);
  m_undoButton->setToolTip(
      tr("Put the settings before the last edit back (Ctrl+Z); previewed, not sent."));
  for (QPushButton* b : {m_uploadButton, m_applyButton, m_revertButton, m_undoButton})
    buttons->addWidget(b);
  buttons->addStretch(1);
  right->addLayout(buttons);
  m_status = new QLabel;
  m_status->setObjectName(QStringLiteral("controlStatus"));
  m_status->setWordWrap(true);
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  right->addWidget(m_status);
  m_running = new QLabel;
  m_running->setObjectName(QStringLiteral("runningLabel"));
  m_running->setWordWrap(true);
  m_running->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_running->setToolTip(tr("Which design the device runs, and what Apply or Upload would send"));
  right->addWidget(m_running);
  m_deviceCheckLabel = new QLabel;
  m_deviceCheckLabel->setObjectName(QStringLiteral("deviceCheckLabel"));
  m_deviceCheckLabel->setWordWrap(true);
  m_deviceCheckLabel->setToolTip(
      tr("The gains the device reported (CONTROLLER_INFO) after the last "
         "accepted SET_MPC, against this page's design."));
  right->addWidget(m_deviceCheckLabel);

  m_comparison = new QTableWidget(kRows, 3, this);
  m_comparison->setObjectName(QStringLiteral("comparisonTable"));
  m_comparison->setVerticalHeaderLabels({tr("Step overshoot [%]"), tr("Step settling [s]"),
                                         tr("Step final error [m]"), tr("Sine RMS error [m]"),
                                         tr("Peak duty [%]"), tr("Solve time, STM32 [µs]")});
  m_comparison->setToolTip(
      tr("The edited design on the linear model and on the simulated rig (the device logic on "
         "the nonlinear plant, judged by the encoder), beside the running design's prediction "
         "on the rig. Settling: 2 % band; sine: its second period."));
  m_comparison->setEditTriggers(QAbstractItemView::NoEditTriggers);
  m_comparison->setSelectionMode(QAbstractItemView::NoSelection);
  m_comparison->horizontalHeader()->setSectionResizeMode(QHeaderView::Stretch);
  m_comparison->verticalHeader()->setDefaultSectionSize(fontMetrics().height() + 6);
  m_comparison->verticalHeader()->setSectionResizeMode(QHeaderView::Fixed);
  m_comparison->setVerticalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  m_comparison->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  m_comparison->setFixedHeight(m_comparison->horizontalHeader()->sizeHint().height() +
                               m_comparison->verticalHeader()->length() +
                               2 * m_comparison->frameWidth());
  right->addWidget(m_comparison);
  m_gains = new QLabel(tr("No design yet."));
  m_gains->setObjectName(QStringLiteral("gainsLabel"));
  m_gains->setWordWrap(true);
  m_gains->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_gains->setToolTip(tr("First move of the unconstrained law Δu = Ky r − Kmpc xa; xa = [Δx; y]."));
  right->addWidget(m_gains);

  const auto makePlot = [this](const char* name, const QString& title) {
    auto* p = new PalettePlot(this);
    p->setObjectName(QString::fromLatin1(name));
    p->setMinimumHeight(160);
    p->plotLayout()->insertRow(0);
    p->plotLayout()->addElement(0, 0, new QCPTextElement(p, title));
    p->xAxis->setLabel(tr("time [s]"));
    p->yAxis->setLabel(tr("position [m]"));
    const struct {
      QString name;
      SeriesKind kind;
    } graphs[] = {{tr("on the device"), SeriesKind::kRunning},
                  {tr("reference"), SeriesKind::kReference},
                  {tr("model"), SeriesKind::kModel},
                  {tr("rig: encoder"), SeriesKind::kEncoder},
                  {tr("rig: estimate"), SeriesKind::kEstimate}};
    for (const auto& g : graphs) {
      QCPGraph* graph = p->addGraph();
      graph->setName(g.name);
      graph->setPen(seriesPen(g.kind));
    }
    p->graph(kRunningGraph)->removeFromLegend();  // until there is a running design to draw
    putLegendAbove(*p);
    applyPlotPalette(*p, palette());  // the title and the legend, too
    p->setToolTip(
        tr("Closed-loop preview of the edited design: the linear model, and the simulated rig "
           "(the device logic on the nonlinear plant); in grey the running design's rig "
           "prediction. Position [m] against time [s]."));
    return p;
  };
  m_resultTabs = new QTabWidget(this);
  m_resultTabs->setObjectName(QStringLiteral("resultTabs"));
  auto* previews = new QWidget(m_resultTabs);
  auto* previewRow = new QHBoxLayout(previews);
  previewRow->setContentsMargins(0, 0, 0, 0);
  m_stepPlot = makePlot("stepPlot", tr("2 m step"));
  m_sinePlot = makePlot("sinePlot", tr("2 m sine, 10 s period"));
  previewRow->addWidget(m_stepPlot);
  previewRow->addWidget(m_sinePlot);
  m_resultTabs->addTab(previews, tr("Preview"));

  auto* tradeOff = new QWidget(m_resultTabs);
  auto* tradeRow = new QHBoxLayout(tradeOff);
  tradeRow->setContentsMargins(0, 0, 0, 0);
  m_tradeOffPlot = new PalettePlot(tradeOff);
  m_tradeOffPlot->setObjectName(QStringLiteral("tradeOffPlot"));
  m_tradeOffPlot->setMinimumHeight(160);
  m_tradeOffPlot->xAxis->setLabel(tr("step settling time [s]"));
  m_tradeOffPlot->yAxis->setLabel(tr("step overshoot [%]"));
  const struct {
    QString name;
    QColor color;
    double size;
  } sets[] = {{tr("model only"), series::kGrey, 5},
              {tr("rig: misses"), series::kOrange, 7},
              {tr("rig: meets"), series::kGreen, 8},
              {tr("selected"), series::kBlue, 14}};
  for (const auto& s : sets) {
    QCPGraph* g = m_tradeOffPlot->addGraph();
    g->setName(s.name);
    g->setLineStyle(QCPGraph::lsNone);
    g->setScatterStyle(QCPScatterStyle(s.name == tr("selected") ? QCPScatterStyle::ssCircle
                                                                 : QCPScatterStyle::ssDisc,
                                       s.color, s.size));
    g->setPen(QPen(s.color, 2));
  }
  putLegendAbove(*m_tradeOffPlot);
  applyPlotPalette(*m_tradeOffPlot, palette());
  m_tradeOffPlot->setToolTip(tr("Each weight set the search scored: step overshoot against "
                                "settling time (a step that never settled is drawn at the run's "
                                "end); the dashed lines are the limits. Click a point to select "
                                "it."));
  tradeRow->addWidget(m_tradeOffPlot, 3);
  auto* pick = new QVBoxLayout;
  m_candidates = new QTableWidget(0, 9, tradeOff);
  m_candidates->setObjectName(QStringLiteral("candidateTable"));
  m_candidates->setHorizontalHeaderLabels({tr("R"), tr("w speed"), tr("Np"), tr("Nc"),
                                           tr("overshoot %"), tr("settling s"), tr("sine RMS m"),
                                           tr("peak duty %"), tr("verdict")});
  m_candidates->setEditTriggers(QAbstractItemView::NoEditTriggers);
  m_candidates->setSelectionBehavior(QAbstractItemView::SelectRows);
  m_candidates->setSelectionMode(QAbstractItemView::SingleSelection);
  m_candidates->verticalHeader()->setVisible(false);
  m_candidates->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  m_candidates->horizontalHeader()->setStretchLastSection(true);
  m_candidates->setToolTip(tr("The weight sets the search ran on the rig, best first (the "
                              "worst metric over its limit), then those scored on the model "
                              "only"));
  pick->addWidget(m_candidates, 1);
  m_useCandidate = new QPushButton(tr("Use selected"), tradeOff);
  m_useCandidate->setObjectName(QStringLiteral("useCandidateButton"));
  m_useCandidate->setToolTip(tr("Put the selected weight set into the settings (previewed; "
                                "Upload or Apply sends it)"));
  pick->addWidget(m_useCandidate);
  tradeRow->addLayout(pick, 4);
  m_resultTabs->addTab(tradeOff, tr("Trade-off"));
  right->addWidget(m_resultTabs, 1);

  connect(m_uploadButton, &QPushButton::clicked, this, [this] { upload(); });
  connect(m_applyButton, &QPushButton::clicked, this, [this] { applyLive(); });
  connect(m_revertButton, &QPushButton::clicked, this, &ControlPage::revert);
  connect(m_undoButton, &QPushButton::clicked, this, &ControlPage::undo);
  connect(m_useCandidate, &QPushButton::clicked, this, [this] {
    const auto rows = m_candidates->selectionModel()->selectedRows();
    if (!rows.isEmpty()) useCandidate(rows.first().row());
  });
  connect(m_candidates, &QTableWidget::itemSelectionChanged, this, [this] {
    showTradeOff();
    updateButtons();
  });
  connect(m_tradeOffPlot, &QCustomPlot::plottableClick, this,
          [this](QCPAbstractPlottable* p, int index, QMouseEvent*) {
            // The point's candidate is the table row with its coordinates.
            const auto* g = qobject_cast<QCPGraph*>(p);
            if (g == nullptr || index < 0 || index >= g->dataCount() || tuneResult() == nullptr)
              return;
            const QCPGraphData d = *(g->data()->at(index));
            const auto& all = tuneResult()->candidates;
            const double within = wf::PreviewOptions{}.stepSeconds;
            for (int row = 0; row < m_candidates->rowCount(); ++row) {
              const auto& c = all[static_cast<std::size_t>(row)];
              const wf::TuneMetrics& m = c.rig ? *c.rig : c.model;
              const double x = m.settlingS < 0 ? within : m.settlingS;
              if (std::abs(x - d.key) < 1e-9 && std::abs(std::max(0.0, m.overshootPercent) - d.value) < 1e-9) {
                m_candidates->selectRow(row);
                return;
              }
            }
          });
  for (QSpinBox* s : {m_np, m_nc}) {
    connect(s, &QSpinBox::valueChanged, this, [this, s] { onSettingEdited(s); });
  }
  for (QDoubleSpinBox* s :
       {m_r, m_wPos, m_wSpeed, m_uMin, m_uMax, m_duMin, m_duMax, m_yMin, m_yMax}) {
    connect(s, &QDoubleSpinBox::valueChanged, this, [this, s] { onSettingEdited(s); });
  }
  for (QCheckBox* c : {m_posLimits, m_preview}) {
    connect(c, &QCheckBox::toggled, this, [this, c] { onSettingEdited(c); });
  }
  connect(m_posLimits, &QCheckBox::toggled, this, [this](bool on) {
    m_yMin->setEnabled(on);
    m_yMax->setEnabled(on);
  });
  m_yMin->setEnabled(false);
  m_yMax->setEnabled(false);
  connect(m_estimator, &QComboBox::currentIndexChanged, this,
          [this] { onSettingEdited(m_estimator); });
}

// --- Settings --------------------------------------------------------------------------------

protocol::SetMpc ControlPage::mpcSettings() const {
  protocol::SetMpc m;
  m.np = static_cast<std::uint8_t>(m_np->value());
  m.nc = static_cast<std::uint8_t>(m_nc->value());
  m.rWeight = static_cast<float>(m_r->value());
  m.outputWeight = {static_cast<float>(m_wPos->value()), static_cast<float>(m_wSpeed->value())};
  m.uMin = static_cast<float>(m_uMin->value());
  m.uMax = static_cast<float>(m_uMax->value());
  m.duMin = static_cast<float>(m_duMin->value());
  m.duMax = static_cast<float>(m_duMax->value());
  m.flags = 0;
  if (m_preview->isChecked()) m.flags |= protocol::SetMpc::kFlagReferencePreview;
  if (m_posLimits->isChecked()) {
    m.flags |= protocol::SetMpc::kFlagOutputBounds;
    m.yMin = {static_cast<float>(m_yMin->value()), -kSpeedBound};
    m.yMax = {static_cast<float>(m_yMax->value()), kSpeedBound};
  }
  return m;
}

protocol::SetEstimator ControlPage::estimatorSettings() const {
  app::TrackPlan plan;
  QString error;
  if (estimatorPlan(plan, error)) return plan.estimator;
  protocol::SetEstimator e;  // what discreteModel() refuses, with the reason
  e.kind = static_cast<protocol::EstimatorKind>(m_estimator->currentData().toInt());
  return e;
}

bool ControlPage::estimatorPlan(app::TrackPlan& plan, QString& error) const {
  if (m_workspace.model() == nullptr) {
    error = tr("no model: identify one on the Identify page (or load one) first");
    return false;
  }
  app::workflow::EstimatorModels models;
  if (const app::workflow::Step s =
          app::workflow::estimatorModelsOf(*m_workspace.model(), models, deviceTs());
      !s.ok()) {
    error = tr("the model cannot be discretised: %1").arg(s.message);
    return false;
  }
  const auto kind = static_cast<protocol::EstimatorKind>(m_estimator->currentData().toInt());
  if (const app::workflow::Step s = app::workflow::configureEstimator(kind, models, plan);
      !s.ok()) {
    error = tr("%1: fit it on the Identify page (Friction-aware fit and armature, with the "
               "identification experiment's staircases) or choose another estimator")
                .arg(s.message);
    return false;
  }
  return true;
}

void ControlPage::applyToWidgets(const Settings& s) {
  const protocol::SetMpc& m = s.mpc;
  const bool was = m_applying;
  m_applying = true;
  m_np->setValue(m.np);
  m_nc->setValue(m.nc);
  m_r->setValue(m.rWeight);
  m_wPos->setValue(m.outputWeight[0]);
  m_wSpeed->setValue(m.outputWeight[1]);
  m_uMin->setValue(m.uMin);
  m_uMax->setValue(m.uMax);
  m_duMin->setValue(m.duMin);
  m_duMax->setValue(m.duMax);
  m_preview->setChecked((m.flags & protocol::SetMpc::kFlagReferencePreview) != 0);
  const bool bounds = (m.flags & protocol::SetMpc::kFlagOutputBounds) != 0;
  m_posLimits->setChecked(bounds);
  if (bounds) {
    m_yMin->setValue(m.yMin[0]);
    m_yMax->setValue(m.yMax[0]);
  }
  m_estimator->setCurrentIndex(
      std::max(0, m_estimator->findData(static_cast<int>(s.estimator.kind))));
  m_applying = was;
}

void ControlPage::setSettings(const protocol::SetMpc& mpc,
                              const protocol::SetEstimator& estimator) {
  m_undo.push_back(m_lastSettings);
  applyToWidgets({mpc, estimator});
  m_lastSettings = currentSettings();
  m_lastEdited = nullptr;
  schedulePreview();
}

void ControlPage::onSettingEdited(QObject* source) {
  if (m_applying) return;
  if (source != m_lastEdited) m_undo.push_back(m_lastSettings);  // a run of edits is one step
  m_lastEdited = source;
  m_lastSettings = currentSettings();
  schedulePreview();
}

bool ControlPage::undo() {
  if (m_undo.empty()) return false;
  const Settings previous = m_undo.back();
  m_undo.pop_back();
  applyToWidgets(previous);
  m_lastSettings = previous;
  m_lastEdited = nullptr;
  setStatus(tr("Undone: the settings before the last edit are back (previewed, not sent)."), false);
  schedulePreview();
  return true;
}

// --- The device and the model ------------------------------------------------------------------

void ControlPage::onLinkChanged(app::DeviceLink* link) {
  const bool wasSending = m_sequence != nullptr;
  if (m_sequence != nullptr) {
    m_sequence->cancel();
    m_sequence->deleteLater();
    m_sequence = nullptr;
  }
  if (wasSending) emit deviceAnswered(false, tr("the link changed before the device answered"));
  m_link = link;
  m_deviceMode = protocol::Mode::kIdle;
  m_accepted.clear();  // a new device holds no controller of ours
  m_expectInfo = false;
  m_deviceCheck = {};
  m_deviceCheckLabel->clear();
  if (link != nullptr) {
    connect(link, &app::DeviceLink::telemetryReceived, this, [this](const protocol::Telemetry& t) {
      if (t.mode != m_deviceMode) {
        m_deviceMode = t.mode;
        updateButtons();
        updateRunningLabel();
      }
    });
    // The device's control period may differ from the one previewed: preview again.
    connect(link, &app::DeviceLink::helloReceived, this, [this] { schedulePreview(); });
    connect(link, &app::DeviceLink::controllerInfoReceived, this, &ControlPage::onControllerInfo);
    connect(link, &app::DeviceLink::stateChanged, this, [this] {
      updateButtons();
      updateRunningLabel();
    });
  }
  showComparison();
  updateButtons();
  updateRunningLabel();
}

bool ControlPage::connected() const {
  return m_link != nullptr && m_link->state() == app::DeviceLink::State::Connected;
}

bool ControlPage::deviceInClosedLoop() const {
  return connected() && m_deviceMode == protocol::Mode::kClosedLoop;
}

double ControlPage::deviceTs() const {
  if (const double reported = app::reportedControlPeriodS(m_link); reported > 0) return reported;
  if (m_workspace.model() != nullptr && m_workspace.model()->ts > 0) return m_workspace.model()->ts;
  return app::firmwareControlPeriodS();
}

bool ControlPage::validate(const protocol::SetMpc& m, QString& error) const {
  // The device's own check, with its limits (the Discovery board's before any device answered).
  const protocol::DeviceLimits limits = m_link != nullptr && m_link->hasDeviceInfo()
                                            ? protocol::limitsOf(m_link->deviceInfo())
                                            : protocol::kDeviceLimits;
  if (const protocol::FieldError e = protocol::check(m, limits); !e.ok()) {
    // The device's words, with the field as the page labels it: "outputWeight" alone does not
    // say whether the position or the speed weight is wrong.
    error = app::fieldErrorText(e);
    if (const QString label = fieldLabel(e, m); !label.isEmpty())
      error.insert(static_cast<qsizetype>(std::strlen(protocol::fieldName(e.field))),
                   QStringLiteral(" (%1)").arg(label));
  } else if (m_workspace.model() == nullptr) {
    error = tr("no model: identify one on the Identify page (or load one) first");
  } else {
    return true;
  }
  return false;
}

bool ControlPage::discreteModel(model::StateSpaceXd& out, QString& error) const {
  app::TrackPlan plan;
  if (!estimatorPlan(plan, error)) return false;
  out = plan.model;
  return true;
}

// --- Previews --------------------------------------------------------------------------------

void ControlPage::schedulePreview() {
  QString error;
  if (m_workspace.model() == nullptr) {
    m_previewTimer.stop();
    m_previewError = tr("no model: identify one on the Identify page (or load one) first");
    setStatus(tr("No model yet: accept a fit or load a model on the Identify page; the design "
                 "and its previews follow."),
              false);
  } else if (!validate(mpcSettings(), error)) {
    m_previewTimer.stop();
    m_previewError = error;
    setStatus(tr("Not valid: %1. Nothing is previewed or sent until it is.").arg(error), true);
  } else {
    m_previewError.clear();
    m_previewTimer.start();
  }
  showComparison();
  updateButtons();
  updateRunningLabel();
}

void ControlPage::requestPreview() {
  PreviewRequest r;
  QString error;
  if (!discreteModel(r.discrete, error)) {
    m_previewError = error;
    setStatus(tr("Not previewed: %1.").arg(error), true);
    updateButtons();
    return;
  }
  r.options.inputOffset = m_workspace.model()->input_offset;
  r.id = ++m_previewId;
  r.mpc = mpcSettings();
  r.estimator = estimatorSettings();
  m_previewSettings = {r.mpc, r.estimator};
  m_previewTs = r.discrete.ts;
  m_previewWorker->request(std::move(r));
  showComparison();
}

bool ControlPage::design(QString* errorOut) {
  QString error;
  if (!validate(mpcSettings(), error)) {
    setStatus(tr("Design refused: %1.").arg(error), true);
    if (errorOut) *errorOut = error;
    return false;
  }
  m_previewTimer.stop();
  m_previewError.clear();
  requestPreview();
  if (!m_previewError.isEmpty()) {
    if (errorOut) *errorOut = m_previewError;
    return false;
  }
  if (errorOut) errorOut->clear();
  return true;
}

void ControlPage::onPreviewFinished(int id, bool ok) {
  if (id != m_previewId) return;  // an older request's answer
  if (ok) {
    m_shown = m_previewWorker->result();
    m_shownSettings = m_previewSettings;
    m_shownTs = m_previewTs;
    m_previewError.clear();
    // The model may have gone while the preview ran (a new session): then no warning.
    const QStringList limits = m_workspace.model() != nullptr
                                   ? app::workflow::deviceModelLimits(*m_workspace.model())
                                   : QStringList{};
    if (!m_shown->loop.stable()) {
      // Before anything else: no estimator or rig run makes up for it.
      setStatus(tr("Designed, but it is %1.").arg(m_shown->loop.text()), true);
    } else if (!m_shown->rigError.isEmpty()) {
      setStatus(tr("Designed, but the device logic refused it in the rig preview: %1.")
                    .arg(m_shown->rigError),
                true);
    } else if (!limits.isEmpty()) {
      // The rig preview runs the device logic as it is: its estimate shows the consequence.
      setStatus(tr("Designed (not sent yet); %1.").arg(limits.join(QStringLiteral("; "))), true);
    } else if (m_status->text().startsWith(tr("Not valid")) ||
               m_status->text().startsWith(tr("Design refused")) ||
               m_status->text().startsWith(tr("Designed, but")) ||
               m_status->text().startsWith(tr("No model"))) {
      setStatus(QString(), false);
    }
  } else {
    m_previewError = m_previewWorker->errorString();
    setStatus(tr("Design refused: %1.").arg(m_previewError), true);
  }
  showPreview();
  updateButtons();
  updateRunningLabel();
  emit previewReady(ok);
}

bool ControlPage::previewCurrent() const {
  return m_shown != nullptr && m_previewError.isEmpty() && !m_previewTimer.isActive() &&
         !m_previewWorker->isBusy() && m_shownSettings == currentSettings() &&
         m_shownTs == deviceTs();
}

const app::ControllerFile& ControlPage::designResult() const {
  static const app::ControllerFile none;
  return m_shown ? m_shown->design : none;
}

QJsonObject ControlPage::previewResult() const {
  return m_shown ? m_shown->metrics() : QJsonObject{};
}

const wf::DesignPreview* ControlPage::runningPreview() const {
  return m_accepted.empty() ? nullptr : m_accepted.back().preview.get();
}

void ControlPage::showPreview() {
  const wf::DesignPreview* p = m_shown.get();
  const wf::DesignPreview* running = runningPreview();
  const struct {
    QCustomPlot* plot;
    const wf::PreviewTrace* trace;
    const wf::PreviewTrace* run;
  } plots[] = {{m_stepPlot, p ? &p->step : nullptr, running ? &running->step : nullptr},
               {m_sinePlot, p ? &p->sine : nullptr, running ? &running->sine : nullptr}};
  for (const auto& pl : plots) {
    for (int g = 0; g < pl.plot->graphCount(); ++g) pl.plot->graph(g)->data()->clear();
    if (pl.trace != nullptr) {
      const wf::PreviewTrace& tr = *pl.trace;
      const QVector<double> t(tr.t.begin(), tr.t.end());
      const auto series = [&](int graph, const std::vector<double>& y) {
        const auto n = std::min<qsizetype>(t.size(), static_cast<qsizetype>(y.size()));
        pl.plot->graph(graph)->setData(t.first(n), QVector<double>(y.begin(), y.begin() + n), true);
      };
      series(kReferenceGraph, tr.reference);
      series(kModelGraph, tr.position);
      series(kEncoderGraph, tr.encoder);
      series(kEstimateGraph, tr.estimate);
    }
    // The running design's prediction, unless it is the design shown.
    if (pl.run != nullptr && running != p) {
      const wf::PreviewTrace& r = *pl.run;
      const std::vector<double>& y = r.encoder.empty() ? r.position : r.encoder;
      const auto n = std::min(r.t.size(), y.size());
      pl.plot->graph(kRunningGraph)
          ->setData(QVector<double>(r.t.begin(), r.t.begin() + static_cast<qsizetype>(n)),
                    QVector<double>(y.begin(), y.begin() + static_cast<qsizetype>(n)), true);
    }
    // The running design's prediction, in the legend only while it is drawn.
    const bool showRunning = pl.run != nullptr && running != p;
    QCPGraph* runningGraph = pl.plot->graph(kRunningGraph);
    runningGraph->setVisible(showRunning);
    if (showRunning) runningGraph->addToLegend();
    else runningGraph->removeFromLegend();
    pl.plot->rescaleAxes();
    pl.plot->yAxis->scaleRange(1.1, pl.plot->yAxis->range().center());
    pl.plot->replot();
  }
  if (p == nullptr) {
    m_gains->setText(m_workspace.model() == nullptr ? tr("No design yet: no model.")
                                                    : tr("No design yet."));
  } else {
    m_gains->setText(tr("Gains: Ky = %1, Kmpc = %2; %3 constraints, Ts %4 s.\nLoop: %5.")
                         .arg(vectorText(p->design.ky), vectorText(p->design.kmpc))
                         .arg(p->design.constraints)
                         .arg(p->design.ts)
                         .arg(p->loop.text()));
  }
  showComparison();
}

void ControlPage::showComparison() {
  const wf::DesignPreview* p = m_shown.get();
  const wf::DesignPreview* running = runningPreview();
  const bool current = previewCurrent();
  const bool pending = m_previewTimer.isActive() || m_previewWorker->isBusy();
  const QString edited = pending ? tr("Edited (previewing…)")
                         : !m_previewError.isEmpty() ? tr("Edited (not valid)")
                         : current                   ? tr("Edited")
                                                     : tr("Edited (out of date)");
  m_comparison->setHorizontalHeaderLabels(
      {tr("%1: model").arg(edited), tr("%1: rig").arg(edited), tr("On the device: rig")});
  const double within = wf::PreviewOptions{}.stepSeconds;
  const auto column = [&](int col, const wf::DesignPreview* d, bool rig) {
    for (int row = 0; row < kRows; ++row) {
      QString text = QStringLiteral("—");
      if (d != nullptr) {
        const QJsonObject& step = rig ? d->step.rig : d->step.model;
        const QJsonObject& sine = rig ? d->sine.rig : d->sine.model;
        if (row == kSineRmsRow) {
          text = cell(sine, kSineRmsRow, within);
        } else if (row == kPeakDutyRow) {
          if (!step.isEmpty())
            text = QString::number(std::max(step["peak_duty_percent"].toDouble(),
                                            sine["peak_duty_percent"].toDouble()),
                                   'f', 0);
        } else if (row == kSolveRow) {
          if (rig && !step.isEmpty()) text = QString::number(d->stm32SolveUs, 'f', 0);
        } else {
          text = cell(step, static_cast<Row>(row), within);
        }
      }
      auto* item = new QTableWidgetItem(text);
      item->setTextAlignment(Qt::AlignCenter);
      m_comparison->setItem(row, col, item);
    }
  };
  column(0, p, false);
  column(1, p, true);
  column(2, running, true);
}

// --- Sending ---------------------------------------------------------------------------------

QString ControlPage::pendingChange() const {
  const Settings now = currentSettings();
  const Settings* running = m_accepted.empty() ? nullptr : &m_accepted.back().settings;
  if (running != nullptr && *running == now) return {};
  QStringList changes;
  if (running == nullptr) {
    changes << tr("Np %1, Nc %2, R %3, weights %4 / %5, duty %6 … %7 %, Δu %8 … %9 %/sample")
                   .arg(now.mpc.np)
                   .arg(now.mpc.nc)
                   .arg(number(now.mpc.rWeight))
                   .arg(number(now.mpc.outputWeight[0]))
                   .arg(number(now.mpc.outputWeight[1]))
                   .arg(number(now.mpc.uMin))
                   .arg(number(now.mpc.uMax))
                   .arg(number(now.mpc.duMin))
                   .arg(number(now.mpc.duMax));
  } else {
    const protocol::SetMpc& a = running->mpc;
    const protocol::SetMpc& b = now.mpc;
    const auto diff = [&](const QString& name, double x, double y) {
      if (static_cast<float>(x) != static_cast<float>(y))
        changes << QStringLiteral("%1 %2 → %3").arg(name, number(x), number(y));
    };
    diff(tr("Np"), a.np, b.np);
    diff(tr("Nc"), a.nc, b.nc);
    diff(tr("R"), a.rWeight, b.rWeight);
    diff(tr("position weight"), a.outputWeight[0], b.outputWeight[0]);
    diff(tr("speed weight"), a.outputWeight[1], b.outputWeight[1]);
    diff(tr("duty min"), a.uMin, b.uMin);
    diff(tr("duty max"), a.uMax, b.uMax);
    diff(tr("Δu min"), a.duMin, b.duMin);
    diff(tr("Δu max"), a.duMax, b.duMax);
    const auto flag = [&](const QString& name, std::uint8_t bit) {
      if ((a.flags & bit) != (b.flags & bit))
        changes << QStringLiteral("%1 %2").arg(name, (b.flags & bit) ? tr("on") : tr("off"));
    };
    flag(tr("reference preview"), protocol::SetMpc::kFlagReferencePreview);
    flag(tr("position limits"), protocol::SetMpc::kFlagOutputBounds);
    if ((b.flags & protocol::SetMpc::kFlagOutputBounds) != 0) {
      diff(tr("position min"), a.yMin[0], b.yMin[0]);
      diff(tr("position max"), a.yMax[0], b.yMax[0]);
    }
    if (running->estimator.kind != now.estimator.kind)
      changes << tr("estimator %1").arg(m_estimator->currentText());
  }
  QString text = changes.join(QStringLiteral(", "));
  // What the preview predicts, against the running design's prediction.
  const wf::DesignPreview* r = runningPreview();
  if (previewCurrent() && r != nullptr && !m_shown->step.rig.isEmpty() && !r->step.rig.isEmpty()) {
    text += tr("; on the rig the step overshoot goes %1 → %2 %, the sine RMS %3 → %4 m")
                .arg(std::max(0.0, r->step.rig["overshoot_percent"].toDouble()), 0, 'f', 1)
                .arg(std::max(0.0, m_shown->step.rig["overshoot_percent"].toDouble()), 0, 'f', 1)
                .arg(r->sine.rig["rms_error_m"].toDouble(), 0, 'f', 3)
                .arg(m_shown->sine.rig["rms_error_m"].toDouble(), 0, 'f', 3);
  }
  return text;
}

bool ControlPage::upload(QString* errorOut) {
  const auto fail = [&](const QString& e) {
    setStatus(tr("Not uploaded: %1.").arg(e), true);
    if (errorOut) *errorOut = e;
    return false;
  };
  QString error;
  if (!validate(mpcSettings(), error)) return fail(error);
  if (m_sequence != nullptr) return fail(tr("the device has not answered the last command yet"));
  if (!connected()) return fail(tr("no device connected (Connect page)"));
  if (deviceInClosedLoop()) {
    return fail(tr("the device runs closed loop; Apply sends new weights live, and a new model "
                   "or estimator waits until the run is stopped"));
  }
  if (!previewCurrent()) return fail(tr("the preview of the latest edit is still being computed"));
  if (!sendToDevice(Send::kUpload, {currentSettings(), m_shown, tr("uploaded")}, error))
    return fail(error);
  if (errorOut) errorOut->clear();
  return true;
}

bool ControlPage::applyLive(QString* errorOut) {
  const auto fail = [&](const QString& e) {
    setStatus(tr("Not applied: %1.").arg(e), true);
    if (errorOut) *errorOut = e;
    return false;
  };
  QString error;
  if (!validate(mpcSettings(), error)) return fail(error);
  if (!deviceInClosedLoop())
    return fail(tr("the device is not running closed loop (Upload sends a design while it is "
                   "stopped)"));
  if (m_accepted.empty()) return fail(tr("the device runs none of this page's controllers"));
  if (m_sequence != nullptr) return fail(tr("the device has not answered the last command yet"));
  if (!previewCurrent()) return fail(tr("the preview of the latest edit is still being computed"));
  const Settings now = currentSettings();
  if (now.estimator.kind != m_accepted.back().settings.estimator.kind)
    return fail(tr("the estimator changes only while the motor is stopped: stop the run, then "
                   "Upload"));
  if (now == m_accepted.back().settings) return fail(tr("the settings are what the device runs"));
  const QString what = pendingChange();
  if (!sendToDevice(Send::kApply, {now, m_shown, tr("applied live")}, error)) return fail(error);
  setStatus(tr("Applying to the running motor (SET_MPC): %1…").arg(what), false);
  if (errorOut) errorOut->clear();
  return true;
}

void ControlPage::revert() {
  if (m_accepted.size() < 2) {
    setStatus(tr("Nothing to revert to: the device has accepted one controller or none."), true);
    return;
  }
  if (m_sequence != nullptr) {
    setStatus(tr("Revert waits: the device has not answered the last command yet."), true);
    return;
  }
  const Accepted previous = m_accepted[m_accepted.size() - 2];
  m_undo.push_back(m_lastSettings);
  applyToWidgets(previous.settings);
  m_lastSettings = previous.settings;
  m_lastEdited = nullptr;
  // The display shows the design going back at once: it was previewed when it was sent.
  m_previewTimer.stop();
  m_shown = previous.preview;
  m_shownSettings = previous.settings;
  m_shownTs = previous.preview->design.ts;
  m_previewError.clear();
  showPreview();
  QString error;
  if (!sendToDevice(Send::kRevert, {previous.settings, previous.preview, tr("reverted")}, error))
    setStatus(tr("Revert failed: %1.").arg(error), true);
  updateButtons();
  updateRunningLabel();
}

bool ControlPage::sendToDevice(Send what, const Accepted& design, QString& error) {
  if (m_link == nullptr) {
    error = tr("no device connected");
    return false;
  }
  if (design.preview == nullptr) {
    error = tr("nothing previewed to send");
    return false;
  }
  model::StateSpaceXd discrete;
  if (!discreteModel(discrete, error)) return false;
  auto* seq = new app::CommandSequence(m_link, this);
  const bool mpcOnly = what == Send::kApply || (what == Send::kRevert && deviceInClosedLoop());
  if (!mpcOnly) seq->addModel(discrete);
  seq->add(design.settings.mpc);
  if (!mpcOnly) seq->add(design.settings.estimator);
  connect(seq, &app::CommandSequence::completed, this, [this] { onSequenceDone(true, QString()); });
  connect(seq, &app::CommandSequence::failed, this,
          [this](const QString& m) { onSequenceDone(false, m); });
  // CONTROLLER_INFO follows the ACK of SET_MPC at once; a later ACK means it was lost.
  connect(seq, &app::CommandSequence::commandAcked, this, [this](const QString& name) {
    m_expectInfo = name == messageName(static_cast<std::uint8_t>(protocol::MessageType::kSetMpc));
  });
  m_sequence = seq;
  m_sending = what;
  m_inFlight = design;
  m_inFlight.how = design.how + QLatin1Char(' ') +
                   QDateTime::currentDateTime().toString(QStringLiteral("HH:mm:ss"));
  m_expectInfo = false;
  if (!seq->start(error)) {
    m_sequence = nullptr;
    delete seq;
    return false;
  }
  if (what != Send::kApply)
    setStatus(what == Send::kRevert ? tr("Reverting on the device…") : tr("Sending to the device…"),
              false);
  updateButtons();
  return true;
}

void ControlPage::onSequenceDone(bool ok, const QString& message) {
  m_sequence->deleteLater();
  m_sequence = nullptr;
  const QString what = m_sending == Send::kUpload  ? tr("uploaded")
                       : m_sending == Send::kApply ? tr("applied live")
                                                   : tr("reverted to the last good one");
  const protocol::SetMpc& m = m_inFlight.settings.mpc;
  const QString settings = tr("Np %1, Nc %2, R %3, weights %4 / %5, Δu %6 … %7 %/sample")
                               .arg(m.np)
                               .arg(m.nc)
                               .arg(number(m.rWeight))
                               .arg(number(m.outputWeight[0]))
                               .arg(number(m.outputWeight[1]))
                               .arg(number(m.duMin))
                               .arg(number(m.duMax));
  QString text;
  if (ok) {
    const QString change = pendingChange();  // against the design before this one
    if (m_sending == Send::kRevert) {
      m_accepted.pop_back();
    } else {
      m_accepted.push_back(m_inFlight);
    }
    m_applying = true;  // our own acceptance: the widgets already show it
    m_workspace.setController(m, m_inFlight.settings.estimator);
    m_applying = false;
    const QString file = saveController(m_inFlight, what);
    text = tr("Accepted by the device (%1): %2.").arg(what, settings);
    if (m_workspace.model() != nullptr) {
      const QStringList limits = app::workflow::deviceModelLimits(*m_workspace.model());
      if (!limits.isEmpty()) text += tr(" Warning: %1.").arg(limits.join(QStringLiteral("; ")));
    }
    m_workspace.log(tr("Control: %1 %2%3 — the device accepted it%4")
                        .arg(what, settings,
                             m_sending == Send::kApply && !change.isEmpty()
                                 ? QStringLiteral(" (%1)").arg(change)
                                 : QString(),
                             file.isEmpty() ? QString() : tr("; saved as %1").arg(file)));
  } else {
    text = tr("%1; the previous controller stays on the device.").arg(message);
    m_workspace.log(LogLevel::kWarning,
                    tr("Control: not %1 (%2): %3").arg(what, settings, message));
  }
  setStatus(text, !ok);
  showPreview();
  updateButtons();
  updateRunningLabel();
  emit deviceAnswered(ok, ok ? text : message);
}

QString ControlPage::saveController(const Accepted& design, const QString& summary) {
  // The design of what was sent, so the file and the device agree even if the Workspace's
  // model changed while the device answered.
  app::ControllerFile file = design.preview->design;
  file.estimator = design.settings.estimator;
  file.model = m_workspace.relative(m_workspace.modelPath());
  const QString path = m_workspace.newPath(QStringLiteral("controller"), QStringLiteral("mpc"),
                                           QStringLiteral("json"));
  QString error;
  if (path.isEmpty() || !app::writeControllerFile(file, path, error)) {
    setStatus(tr("The controller could not be saved in the session (%1).")
                  .arg(error.isEmpty() ? path : error),
              true);
    return {};
  }
  m_applying = true;  // the session reload this may cause is our own controller
  const bool added = m_workspace.addFile(QStringLiteral("controller"), path, summary, error);
  m_applying = false;
  if (!added) {
    setStatus(tr("The controller could not be registered in the session: %1").arg(error), true);
    return {};
  }
  return m_workspace.relative(path);
}

void ControlPage::onControllerInfo(const protocol::ControllerInfo& info) {
  if (!m_expectInfo || m_inFlight.preview == nullptr) return;  // e.g. after SET_MODEL
  m_expectInfo = false;
  const app::ControllerFile& d = m_inFlight.preview->design;  // what the device just accepted
  const protocol::SetMpc& mpc = m_inFlight.settings.mpc;
  const bool sizes = info.nx + info.ny == static_cast<int>(d.kmpc.size()) &&
                     info.ny == static_cast<int>(d.ky.size());
  const bool horizons = info.np == mpc.np && info.nc == mpc.nc;
  double largest = 0, diff = 0;
  if (sizes) {
    for (std::size_t i = 0; i < d.ky.size(); ++i) {
      largest = std::max(largest, std::abs(d.ky[i]));
      diff = std::max(diff, std::abs(d.ky[i] - info.ky[i]));
    }
    for (std::size_t i = 0; i < d.kmpc.size(); ++i) {
      largest = std::max(largest, std::abs(d.kmpc[i]));
      diff = std::max(diff, std::abs(d.kmpc[i] - info.kmpc[i]));
    }
  }
  const double relative = largest > 0 ? diff / largest : diff;
  // The device builds in single precision from a single-precision model.
  constexpr double kTolerance = 1e-3;
  const bool matches = sizes && horizons && relative <= kTolerance;
  m_deviceCheck = QJsonObject{{"matches", matches},
                              {"horizons_match", horizons},
                              {"max_relative_difference", sizes ? relative : -1.0}};
  if (matches) {
    m_deviceCheckLabel->setText(tr("Device gains match the design sent (largest difference %1 "
                                   "of the largest gain; Np %2, Nc %3, %4 constraints).")
                                    .arg(relative, 0, 'g', 2)
                                    .arg(info.np)
                                    .arg(info.nc)
                                    .arg(info.constraints));
    m_deviceCheckLabel->setStyleSheet(QString());
  } else {
    const QString text =
        !sizes ? tr("MISMATCH: the device's controller has %1 states and %2 outputs, the design %3 "
                    "gains.")
                     .arg(info.nx)
                     .arg(info.ny)
                     .arg(d.kmpc.size())
        : !horizons
            ? tr("MISMATCH: the device runs Np %1, Nc %2; the design has Np %3, Nc %4.")
                  .arg(info.np)
                  .arg(info.nc)
                  .arg(mpc.np)
                  .arg(mpc.nc)
            : tr("MISMATCH: the device's gains differ from the design by %1 of the largest gain.")
                  .arg(relative, 0, 'g', 2);
    m_deviceCheckLabel->setText(text);
    m_deviceCheckLabel->setStyleSheet(QStringLiteral("color: #d55e00;"));
    m_workspace.log(LogLevel::kWarning, tr("Control: %1").arg(text));
  }
}

// --- State -----------------------------------------------------------------------------------

void ControlPage::setStatus(const QString& text, bool error) {
  m_status->setText(text);
  m_status->setStyleSheet(error ? QStringLiteral("color: #d55e00;") : QString());
  m_status->setVisible(!text.isEmpty());
}

QString ControlPage::statusText() const {
  return m_status->text();
}

QString ControlPage::runningText() const {
  return m_running->text();
}

void ControlPage::updateRunningLabel() {
  QString text;
  const QString change = pendingChange();
  if (!connected()) {
    text = m_link != nullptr ? tr("The link is lost: what the device runs is not known.")
                             : tr("No device connected: the design is previewed only (Connect "
                                  "page to upload it).");
  } else if (m_accepted.empty()) {
    text = tr("The device runs none of this session's controllers yet.");
    if (m_workspace.model() != nullptr && m_previewError.isEmpty())
      text += tr(" Upload sends: %1.").arg(change);
  } else {
    const Accepted& a = m_accepted.back();
    text = tr("The device runs controller #%1 (%2): Np %3, Nc %4, R %5, weights %6 / %7%8.")
               .arg(m_accepted.size())
               .arg(a.how)
               .arg(a.settings.mpc.np)
               .arg(a.settings.mpc.nc)
               .arg(number(a.settings.mpc.rWeight))
               .arg(number(a.settings.mpc.outputWeight[0]))
               .arg(number(a.settings.mpc.outputWeight[1]))
               .arg(deviceInClosedLoop() ? tr(", in closed loop now") : QString());
    if (change.isEmpty()) {
      text += tr(" The settings shown are what it runs.");
    } else if (!m_previewError.isEmpty()) {
      text += tr("\nEdited: %1; not valid, so nothing is sent.").arg(change);
    } else if (deviceInClosedLoop()) {
      text += tr("\nApply will send SET_MPC: %1.").arg(change);
    } else {
      text += tr("\nUpload will send: %1.").arg(change);
    }
  }
  m_running->setText(text);
}

void ControlPage::updateButtons() {
  const bool closed = deviceInClosedLoop();
  m_ts->setText(m_link != nullptr && m_link->hasDeviceInfo()
                    ? tr("%1 s (device)").arg(deviceTs())
                    : tr("%1 s (model; connect for the device's)").arg(deviceTs()));
  const bool current = previewCurrent();
  const Settings now = currentSettings();
  const QString invalid =
      m_previewError.isEmpty() ? QString() : tr("not valid: %1").arg(m_previewError);
  const QString previewing = tr("the preview of the latest edit is being computed");
  const QString busy = tr("waiting for the device to answer the last command");

  QString upload;
  if (m_workspace.model() == nullptr) upload = tr("no model: accept or load one on the Identify page");
  else if (!connected()) upload = tr("no device connected (Connect page)");
  else if (closed) upload = tr("the device runs closed loop: Apply sends new weights live; a new "
                               "model or estimator waits until the run is stopped");
  else if (m_sequence != nullptr) upload = busy;
  else if (!invalid.isEmpty()) upload = invalid;
  else if (!current) upload = previewing;
  enableFor(m_uploadButton, upload);

  QString apply;
  if (!connected()) apply = tr("no device connected (Connect page)");
  else if (!closed) apply = tr("the device is not running closed loop: Apply retunes a running "
                               "controller (start a run on the Track page; Upload when stopped)");
  else if (m_accepted.empty()) apply = tr("the device runs none of this page's controllers");
  else if (m_sequence != nullptr) apply = busy;
  else if (!invalid.isEmpty()) apply = invalid;
  else if (!current) apply = previewing;
  else if (now.estimator.kind != m_accepted.back().settings.estimator.kind)
    apply = tr("the estimator changes only while the motor is stopped");
  else if (now == m_accepted.back().settings) apply = tr("the settings are what the device runs");
  enableFor(m_applyButton, apply);
  m_applyButton->setToolTip(apply.isEmpty()
                                ? tr("Sends SET_MPC to the running controller: %1").arg(pendingChange())
                                : m_applyButton->toolTip());

  QString revert;
  if (!connected()) revert = tr("no device connected (Connect page)");
  else if (m_accepted.size() < 2) revert = tr("the device has accepted one controller or none: "
                                              "nothing to revert to");
  else if (m_sequence != nullptr) revert = busy;
  enableFor(m_revertButton, revert);
  enableFor(m_undoButton, m_undo.empty() ? tr("no edit to undo") : QString());

  QString tune;
  if (m_workspace.model() == nullptr) tune = tr("no model: accept or load one on the Identify page");
  else if (isTuning()) tune = tr("a search is running");
  else if (tuneSpec().empty()) tune = tr("state at least one limit");
  else if (!invalid.isEmpty()) tune = invalid;
  enableFor(m_tuneButton, tune);
  enableFor(m_cancelTune, isTuning() ? QString() : tr("no search is running"));
  const bool selected = m_candidates->selectionModel() != nullptr &&
                        !m_candidates->selectionModel()->selectedRows().isEmpty();
  enableFor(m_useCandidate, tuneResult() == nullptr ? tr("no search result yet (Tune to spec)")
                            : !selected             ? tr("select a weight set in the table")
                                                    : QString());
}

// --- Tune to spec ------------------------------------------------------------------------------

wf::TuneSpec ControlPage::tuneSpec() const {
  wf::TuneSpec s;
  const auto take = [](const SpecField& f) {
    return f.check->isChecked() ? std::optional<double>(f.spin->value()) : std::nullopt;
  };
  s.overshootPercent = take(m_specOvershoot);
  s.settlingS = take(m_specSettling);
  s.sineRmsM = take(m_specRms);
  s.peakDutyPercent = take(m_specDuty);
  s.duLimitPercent = take(m_specDu);
  return s;
}

void ControlPage::setTuneSpec(const wf::TuneSpec& s) {
  const auto put = [](SpecField& f, const std::optional<double>& v) {
    f.check->setChecked(v.has_value());
    if (v) f.spin->setValue(*v);
  };
  put(m_specOvershoot, s.overshootPercent);
  put(m_specSettling, s.settlingS);
  put(m_specRms, s.sineRmsM);
  put(m_specDuty, s.peakDutyPercent);
  put(m_specDu, s.duLimitPercent);
  updateButtons();
}

bool ControlPage::isTuning() const {
  return m_tuneWorker->isRunning();
}

const wf::TuneResult* ControlPage::tuneResult() const {
  return m_tuneWorker->isRunning() || m_tuneWorker->result().candidates.empty()
             ? nullptr
             : &m_tuneWorker->result();
}

bool ControlPage::startTune(QString* errorOut) {
  const auto fail = [&](const QString& e) {
    m_tuneStatus->setText(tr("Not searched: %1.").arg(e));
    if (errorOut) *errorOut = e;
    return false;
  };
  if (isTuning()) return fail(tr("a search is running"));
  TuneRequest r;
  QString error;
  if (!validate(mpcSettings(), error)) return fail(error);
  if (!discreteModel(r.discrete, error)) return fail(error);
  r.space.preview.inputOffset = m_workspace.model()->input_offset;
  r.spec = tuneSpec();
  if (r.spec.empty()) return fail(tr("state at least one limit"));
  r.base = mpcSettings();
  r.estimator = estimatorSettings();
  r.space.searchHorizons = m_searchHorizons->isChecked();
  if (m_link != nullptr && m_link->hasDeviceInfo())
    r.space.limits = protocol::limitsOf(m_link->deviceInfo());
  const int sets = r.space.size();
  if (!m_tuneWorker->start(std::move(r))) return fail(tr("a search is running"));
  m_tuneEta->start();
  m_tuneStatus->setText(tr("Searching %1 weight sets against %2 with the %3 estimator…")
                            .arg(sets)
                            .arg(tuneSpec().describe(), m_estimator->currentText()));
  m_workspace.log(tr("Control: tune to spec started: %1, %2 weight sets, %3 estimator")
                      .arg(tuneSpec().describe())
                      .arg(sets)
                      .arg(m_estimator->currentText()));
  updateButtons();
  if (errorOut) errorOut->clear();
  return true;
}

void ControlPage::cancelTune() {
  if (!isTuning()) return;
  m_tuneWorker->cancel();
  m_tuneStatus->setText(tr("Cancelling…"));
}

void ControlPage::onTuneFinished(bool ok) {
  if (!ok) {
    const bool cancelled = m_tuneWorker->wasCancelled();
    m_tuneEta->finish(cancelled ? tr("cancelled") : tr("failed"), false);
    m_tuneStatus->setText(cancelled ? tr("Search cancelled; the settings are unchanged.")
                                    : tr("Search failed: %1").arg(m_tuneWorker->errorString()));
    m_workspace.log(cancelled ? LogLevel::kInfo : LogLevel::kWarning,
                    cancelled ? tr("Control: tune to spec cancelled")
                              : tr("Control: tune to spec failed: %1").arg(m_tuneWorker->errorString()));
    updateButtons();
    emit tuneFinished(false);
    return;
  }
  const wf::TuneResult& r = m_tuneWorker->result();
  m_tuneEta->finish(tr("done"), true);
  m_tuneStatus->setText(r.summary + (r.met ? tr(" It is selected: Use selected puts it into the "
                                                "settings.")
                                           : QString()));
  m_tuneStatus->setStyleSheet(r.met ? QString() : QStringLiteral("color: #d55e00;"));
  m_workspace.log(r.met ? LogLevel::kInfo : LogLevel::kWarning,
                  tr("Control: tune to spec (%1 estimator): %2").arg(m_estimator->currentText(), r.summary));
  // The table: every candidate, best first.
  const QSignalBlocker block(m_candidates);
  m_candidates->setRowCount(static_cast<int>(r.candidates.size()));
  for (int row = 0; row < m_candidates->rowCount(); ++row) {
    const wf::TuneCandidate& c = r.candidates[static_cast<std::size_t>(row)];
    const wf::TuneMetrics& m = c.rig ? *c.rig : c.model;
    const QStringList cells{
        number(c.mpc.rWeight),
        number(c.mpc.outputWeight[1]),
        QString::number(c.mpc.np),
        QString::number(c.mpc.nc),
        QString::number(std::max(0.0, m.overshootPercent), 'f', 1),
        m.settlingS < 0 ? tr("never") : QString::number(m.settlingS, 'f', 2),
        QString::number(m.sineRmsM, 'f', 3),
        QString::number(m.peakDutyPercent, 'f', 0),
        !c.rig && c.rigError.isEmpty() ? tr("model only")
        : c.meets                      ? tr("meets (rig)")
                                       : tr("misses: %1").arg(c.misses.join(QStringLiteral("; ")))};
    for (int col = 0; col < cells.size(); ++col)
      m_candidates->setItem(row, col, new QTableWidgetItem(cells[col]));
  }
  m_candidates->selectRow(0);
  m_resultTabs->setCurrentIndex(1);
  showTradeOff();
  updateButtons();
  emit tuneFinished(true);
}

void ControlPage::showTradeOff() {
  for (int g = 0; g < m_tradeOffPlot->graphCount(); ++g) m_tradeOffPlot->graph(g)->data()->clear();
  m_tradeOffPlot->clearItems();
  const wf::TuneResult* r = tuneResult();
  if (r == nullptr) {
    m_tradeOffPlot->replot();
    return;
  }
  const double within = wf::PreviewOptions{}.stepSeconds;
  const auto rows = m_candidates->selectionModel()->selectedRows();
  const int selected = rows.isEmpty() ? -1 : rows.first().row();
  double xMax = 1, yMax = 1;
  for (std::size_t i = 0; i < r->candidates.size(); ++i) {
    const wf::TuneCandidate& c = r->candidates[i];
    const wf::TuneMetrics& m = c.rig ? *c.rig : c.model;
    const double x = m.settlingS < 0 ? within : m.settlingS;
    const double y = std::max(0.0, m.overshootPercent);
    const int graph = !c.rig ? 0 : c.meets ? 2 : 1;
    m_tradeOffPlot->graph(graph)->addData(x, y);
    if (static_cast<int>(i) == selected) m_tradeOffPlot->graph(3)->addData(x, y);
    xMax = std::max(xMax, x);
    yMax = std::max(yMax, y);
  }
  QPen limit(palette().color(QPalette::Text), 1, Qt::DashLine);
  if (r->spec.settlingS) {
    auto* line = new QCPItemStraightLine(m_tradeOffPlot);
    line->point1->setCoords(*r->spec.settlingS, 0);
    line->point2->setCoords(*r->spec.settlingS, 1);
    line->setPen(limit);
    xMax = std::max(xMax, *r->spec.settlingS);
  }
  if (r->spec.overshootPercent) {
    auto* line = new QCPItemStraightLine(m_tradeOffPlot);
    line->point1->setCoords(0, *r->spec.overshootPercent);
    line->point2->setCoords(1, *r->spec.overshootPercent);
    line->setPen(limit);
    yMax = std::max(yMax, *r->spec.overshootPercent);
  }
  m_tradeOffPlot->xAxis->setRange(0, xMax * 1.08);
  m_tradeOffPlot->yAxis->setRange(-0.05 * yMax, yMax * 1.1);
  m_tradeOffPlot->replot();
}

bool ControlPage::useCandidate(int index) {
  const wf::TuneResult* r = tuneResult();
  if (r == nullptr || index < 0 || index >= static_cast<int>(r->candidates.size())) return false;
  const wf::TuneCandidate& c = r->candidates[static_cast<std::size_t>(index)];
  setSettings(c.mpc, estimatorSettings());
  m_settingsTabs->setCurrentIndex(0);
  m_resultTabs->setCurrentIndex(0);
  setStatus(tr("The chosen weights are in the settings (R %1, speed weight %2, Np %3, Nc %4): "
               "previewed below; %5 sends them.")
                .arg(number(c.mpc.rWeight))
                .arg(number(c.mpc.outputWeight[1]))
                .arg(c.mpc.np)
                .arg(c.mpc.nc)
                .arg(deviceInClosedLoop() ? tr("Apply") : tr("Upload")),
            false);
  m_workspace.log(tr("Control: took the tuned weights R %1, speed weight %2, Np %3, Nc %4 into "
                     "the settings")
                      .arg(number(c.mpc.rWeight))
                      .arg(number(c.mpc.outputWeight[1]))
                      .arg(c.mpc.np)
                      .arg(c.mpc.nc));
  return true;
}

// --- Persistence -----------------------------------------------------------------------------

void ControlPage::saveSettings(QSettings& settings) const {
  settings.setValue(QStringLiteral("control/np"), m_np->value());
  settings.setValue(QStringLiteral("control/nc"), m_nc->value());
  settings.setValue(QStringLiteral("control/r"), m_r->value());
  settings.setValue(QStringLiteral("control/positionWeight"), m_wPos->value());
  settings.setValue(QStringLiteral("control/speedWeight"), m_wSpeed->value());
  settings.setValue(QStringLiteral("control/uMin"), m_uMin->value());
  settings.setValue(QStringLiteral("control/uMax"), m_uMax->value());
  settings.setValue(QStringLiteral("control/duMin"), m_duMin->value());
  settings.setValue(QStringLiteral("control/duMax"), m_duMax->value());
  settings.setValue(QStringLiteral("control/positionLimits"), m_posLimits->isChecked());
  settings.setValue(QStringLiteral("control/yMin"), m_yMin->value());
  settings.setValue(QStringLiteral("control/yMax"), m_yMax->value());
  settings.setValue(QStringLiteral("control/preview"), m_preview->isChecked());
  settings.setValue(QStringLiteral("control/estimator"), m_estimator->currentData().toInt());
  settings.setValue(QStringLiteral("control/spec"), tuneSpec().text());
  settings.setValue(QStringLiteral("control/searchHorizons"), m_searchHorizons->isChecked());
}

void ControlPage::restoreSettings(const QSettings& settings) {
  const protocol::SetMpc d;  // the defaults: Table 1
  const auto value = [&](const char* key, double fallback) {
    return settings.value(QStringLiteral("control/%1").arg(QLatin1String(key)), fallback)
        .toDouble();
  };
  const bool was = m_applying;
  m_applying = true;
  m_np->setValue(static_cast<int>(value("np", d.np)));
  m_nc->setValue(static_cast<int>(value("nc", d.nc)));
  m_r->setValue(value("r", d.rWeight));
  m_wPos->setValue(value("positionWeight", d.outputWeight[0]));
  m_wSpeed->setValue(value("speedWeight", d.outputWeight[1]));
  m_uMin->setValue(value("uMin", d.uMin));
  m_uMax->setValue(value("uMax", d.uMax));
  m_duMin->setValue(value("duMin", d.duMin));
  m_duMax->setValue(value("duMax", d.duMax));
  m_posLimits->setChecked(settings.value(QStringLiteral("control/positionLimits"), false).toBool());
  m_yMin->setValue(value("yMin", m_yMin->value()));
  m_yMax->setValue(value("yMax", m_yMax->value()));
  m_preview->setChecked(settings.value(QStringLiteral("control/preview"), false).toBool());
  const int est =
      m_estimator->findData(settings.value(QStringLiteral("control/estimator"), 0).toInt());
  m_estimator->setCurrentIndex(std::max(0, est));
  wf::TuneSpec spec;
  QString ignored;  // a spec from an older version that no longer parses: the defaults stay
  if (wf::TuneSpec::parse(settings.value(QStringLiteral("control/spec")).toString(), spec, ignored))
    setTuneSpec(spec);
  m_searchHorizons->setChecked(
      settings.value(QStringLiteral("control/searchHorizons"), false).toBool());
  m_applying = was;
  m_lastSettings = currentSettings();
  m_lastEdited = nullptr;
  schedulePreview();
}

protocol::SetMpc ControlPage::acceptedMpc() const {
  return m_accepted.empty() ? protocol::SetMpc{} : m_accepted.back().settings.mpc;
}

}  // namespace motorlab::ui
