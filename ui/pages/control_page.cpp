#include "ui/pages/control_page.hpp"

#include <qcustomplot.h>
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QJsonArray>
#include <QLabel>
#include <QPushButton>
#include <QSettings>
#include <QSpinBox>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>

#include "app/link/control_period.hpp"
#include "app/runner/run_recorder.hpp"
#include "app/sim/rig_preview.hpp"
#include "app/workflow/workflow.hpp"
#include "core/ident/model_file.hpp"
#include "core/mpc/closed_loop.hpp"
#include "core/protocol/core_config.hpp"
#include "core/protocol/model_frame.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/protocol_text.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

namespace {

// Okabe–Ito colours, as on the Monitor panel.
using namespace series;  // the plots' colours (ui/scope/plot_palette.hpp)

constexpr double kStepPreviewS = 15.0;
constexpr double kSinePreviewS = 20.0;  // two periods; the metrics score the second
constexpr float kSpeedBound = 1000.0f;  // [m/s] the speed's side of "position limits only"
// STM32F407: 168 MHz, and about three cycles per single-precision multiply-add once the
// operand loads are counted (no cache in front of the SRAM).
constexpr double kMcuHz = 168e6;
constexpr double kCyclesPerMac = 3.0;

protocol::SetReference previewReference(protocol::ReferenceKind kind) {
  protocol::SetReference r;
  r.kind = kind;
  r.amplitude = 2.0f;
  r.period = 10.0f;
  return r;
}

QString vectorText(const std::vector<double>& a) {
  QStringList parts;
  for (double v : a) parts << QString::number(v, 'g', 4);
  return QStringLiteral("[%1]").arg(parts.join(QStringLiteral(", ")));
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

}  // namespace

ControlPage::ControlPage(LinkManager& links, Workspace& workspace, QWidget* parent)
    : QWidget(parent), m_links(links), m_workspace(workspace) {
  qRegisterMetaType<motorlab::protocol::Telemetry>();
  buildUi();
  m_retune.setSingleShot(true);
  m_retune.setInterval(kRetuneDebounceMs);
  connect(&m_retune, &QTimer::timeout, this, &ControlPage::sendRetune);
  connect(&links, &LinkManager::linkChanged, this, &ControlPage::onLinkChanged);
  connect(&workspace, &Workspace::controllerChanged, this, [this] {
    // A session opened elsewhere brings its controller; our own acceptances are already shown.
    if (m_workspace.hasController() && !m_applying && m_sequence == nullptr &&
        !(m_workspace.controller() == mpcSettings())) {
      applyToWidgets(m_workspace.controller(), m_workspace.estimator());
      m_lastSettings = currentSettings();
    }
  });
  connect(&workspace, &Workspace::modelChanged, this, [this] {
    m_design = {};
    m_previewMetricsByRun = {};
    m_gains->setText(tr("No design yet."));
    updateButtons();
  });
  onLinkChanged(links.link());
  m_lastSettings = currentSettings();
  updateButtons();
}

ControlPage::~ControlPage() = default;

void ControlPage::buildUi() {
  auto* root = new QHBoxLayout(this);
  auto* left = new QVBoxLayout;
  root->addLayout(left, 0);

  auto* horizons = new QGroupBox(tr("Horizons and weights"), this);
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
  hf->addRow(tr("Np"), m_np);
  hf->addRow(tr("Nc"), m_nc);
  hf->addRow(tr("Ts"), m_ts);
  hf->addRow(tr("R (on Δu)"), m_r);
  hf->addRow(tr("Position weight"), m_wPos);
  hf->addRow(tr("Speed weight"), m_wSpeed);
  left->addWidget(horizons);

  auto* limits = new QGroupBox(tr("Limits"), this);
  auto* lf = new QFormLayout(limits);
  m_uMin = makeSpin("uMinSpin", -200, 200, -100, 1, 5, tr(" %"), tr("Lowest duty [%], >= -100."));
  m_uMax = makeSpin("uMaxSpin", -200, 200, 100, 1, 5, tr(" %"), tr("Highest duty [%], <= 100."));
  m_duMin = makeSpin("duMinSpin", -200, 200, -100, 1, 1, tr(" %/sample"),
                     tr("Largest duty decrease per sample [%/sample], < 0."));
  m_duMax = makeSpin("duMaxSpin", -200, 200, 100, 1, 1, tr(" %/sample"),
                     tr("Largest duty increase per sample [%/sample], > 0."));
  m_posLimits = new QCheckBox(tr("Position limits"));
  m_posLimits->setObjectName(QStringLiteral("positionLimitsCheck"));
  m_posLimits->setToolTip(tr("Constrain the predicted position to [min, max] [m]."));
  m_yMin = makeSpin("yMinSpin", -1000, 1000, -5, 2, 0.1, tr(" m"), tr("Lowest position [m]."));
  m_yMax = makeSpin("yMaxSpin", -1000, 1000, 5, 2, 0.1, tr(" m"), tr("Highest position [m]."));
  lf->addRow(tr("Duty min"), m_uMin);
  lf->addRow(tr("Duty max"), m_uMax);
  lf->addRow(tr("Δu min"), m_duMin);
  lf->addRow(tr("Δu max"), m_duMax);
  lf->addRow(m_posLimits);
  lf->addRow(tr("Position min"), m_yMin);
  lf->addRow(tr("Position max"), m_yMax);
  left->addWidget(limits);

  auto* options = new QGroupBox(tr("Estimator and reference"), this);
  auto* of = new QFormLayout(options);
  m_estimator = new QComboBox;
  m_estimator->setObjectName(QStringLiteral("estimatorCombo"));
  m_estimator->addItem(tr("Sensorless (model only)"),
                       static_cast<int>(protocol::EstimatorKind::kSensorless));
  m_estimator->addItem(tr("Kalman (encoder)"), static_cast<int>(protocol::EstimatorKind::kKalman));
  m_estimator->setToolTip(
      tr("Sensorless: the paper's estimator, the model driven by the applied "
         "duty. Kalman: corrected by the encoder position."));
  m_preview = new QCheckBox(tr("Reference preview"));
  m_preview->setObjectName(QStringLiteral("controlPreviewCheck"));
  m_preview->setToolTip(tr("Use the future reference r(k+1..k+Np) instead of holding r(k)."));
  m_live = new QCheckBox(tr("Live tuning"));
  m_live->setObjectName(QStringLiteral("liveTuningCheck"));
  m_live->setChecked(true);
  m_live->setToolTip(tr("While the device runs closed loop, send edits as SET_MPC %1 ms after "
                        "the last one (bumpless retune).")
                         .arg(kRetuneDebounceMs));
  of->addRow(tr("Estimator"), m_estimator);
  of->addRow(m_preview);
  of->addRow(m_live);
  left->addWidget(options);

  auto* buttons = new QGridLayout;
  m_designButton = new QPushButton(tr("&Design"));
  m_designButton->setObjectName(QStringLiteral("designButton"));
  m_designButton->setToolTip(tr("Compute the gains and the previews (nothing is sent)."));
  m_uploadButton = new QPushButton(tr("&Upload"));
  m_uploadButton->setObjectName(QStringLiteral("uploadButton"));
  m_uploadButton->setToolTip(tr("Send SET_MODEL, SET_MPC and SET_ESTIMATOR to the device."));
  m_revertButton = new QPushButton(tr("&Revert to last good"));
  m_revertButton->setObjectName(QStringLiteral("revertButton"));
  m_revertButton->setToolTip(
      tr("Re-send the controller the device accepted before the current one."));
  m_undoButton = new QPushButton(tr("Undo edit"));
  m_undoButton->setObjectName(QStringLiteral("undoButton"));
  m_undoButton->setShortcut(QKeySequence::Undo);
  m_undoButton->setToolTip(tr("Put the settings before the last edit back (Ctrl+Z)."));
  buttons->addWidget(m_designButton, 0, 0);
  buttons->addWidget(m_uploadButton, 0, 1);
  buttons->addWidget(m_revertButton, 1, 0);
  buttons->addWidget(m_undoButton, 1, 1);
  left->addLayout(buttons);
  m_status = new QLabel;
  m_status->setObjectName(QStringLiteral("controlStatus"));
  m_status->setWordWrap(true);
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  left->addWidget(m_status);
  m_deviceCheckLabel = new QLabel;
  m_deviceCheckLabel->setObjectName(QStringLiteral("deviceCheckLabel"));
  m_deviceCheckLabel->setWordWrap(true);
  m_deviceCheckLabel->setToolTip(
      tr("The gains the device reported (CONTROLLER_INFO) after the last "
         "accepted SET_MPC, against this page's design."));
  left->addWidget(m_deviceCheckLabel);
  left->addStretch(1);

  auto* right = new QVBoxLayout;
  root->addLayout(right, 1);
  m_gains = new QLabel(tr("No design yet."));
  m_gains->setObjectName(QStringLiteral("gainsLabel"));
  m_gains->setWordWrap(true);
  m_gains->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_gains->setToolTip(tr("First move of the unconstrained law Δu = Ky r − Kmpc xa; xa = [Δx; y]."));
  m_previewMetrics = new QLabel;
  m_previewMetrics->setObjectName(QStringLiteral("previewMetricsLabel"));
  m_previewMetrics->setWordWrap(true);
  m_solveTime = new QLabel;
  m_solveTime->setObjectName(QStringLiteral("solveTimeLabel"));
  m_solveTime->setWordWrap(true);
  m_solveTime->setToolTip(tr("From the QP iterations of the rig preview and the constraint count: "
                             "multiply-adds at %1 cycles each on a %2 MHz Cortex-M4F.")
                              .arg(kCyclesPerMac)
                              .arg(kMcuHz / 1e6));
  right->addWidget(m_gains);
  right->addWidget(m_previewMetrics);
  right->addWidget(m_solveTime);
  const auto makePlot = [this](const char* name, const QString& title) {
    auto* p = new PalettePlot(this);
    p->setObjectName(QString::fromLatin1(name));
    p->setMinimumHeight(180);
    p->plotLayout()->insertRow(0);
    p->plotLayout()->addElement(0, 0, new QCPTextElement(p, title));
    applyPlotPalette(*p, palette());  // the title, too
    p->xAxis->setLabel(tr("time [s]"));
    p->yAxis->setLabel(tr("position [m]"));
    p->legend->setVisible(true);
    const struct {
      QString name;
      QColor color;
      Qt::PenStyle style;
    } graphs[] = {{tr("reference"), kOrange, Qt::SolidLine},
                  {tr("model"), kBlue, Qt::DashLine},
                  {tr("rig (encoder)"), kGreen, Qt::SolidLine},
                  {tr("rig (estimate)"), kPurple, Qt::DotLine}};
    for (const auto& g : graphs) {
      QCPGraph* graph = p->addGraph();
      graph->setName(g.name);
      graph->setPen(QPen(g.color, 1.5, g.style));
    }
    p->setToolTip(
        tr("Closed-loop preview: the linear model, and the simulated rig (the device "
           "logic on the nonlinear plant). Position [m] against time [s]."));
    return p;
  };
  m_stepPlot = makePlot("stepPlot", tr("2 m step"));
  m_sinePlot = makePlot("sinePlot", tr("2 m sine, 10 s period"));
  right->addWidget(m_stepPlot, 1);
  right->addWidget(m_sinePlot, 1);

  connect(m_designButton, &QPushButton::clicked, this, [this] { design(); });
  connect(m_uploadButton, &QPushButton::clicked, this, [this] { upload(); });
  connect(m_revertButton, &QPushButton::clicked, this, &ControlPage::revert);
  connect(m_undoButton, &QPushButton::clicked, this, &ControlPage::undo);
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
  protocol::SetEstimator e;
  e.kind = static_cast<protocol::EstimatorKind>(m_estimator->currentData().toInt());
  return e;
}

void ControlPage::applyToWidgets(const protocol::SetMpc& m, const protocol::SetEstimator& e) {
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
  m_estimator->setCurrentIndex(std::max(0, m_estimator->findData(static_cast<int>(e.kind))));
  m_applying = was;
}

void ControlPage::setSettings(const protocol::SetMpc& mpc,
                              const protocol::SetEstimator& estimator) {
  m_undo.push_back(m_lastSettings);
  applyToWidgets(mpc, estimator);
  m_lastSettings = currentSettings();
  m_lastEdited = nullptr;
  if (m_live->isChecked() && deviceInClosedLoop() && !m_accepted.empty()) m_retune.start();
  updateButtons();
}

void ControlPage::onSettingEdited(QObject* source) {
  if (m_applying) return;
  if (source != m_lastEdited) m_undo.push_back(m_lastSettings);  // a run of edits is one step
  m_lastEdited = source;
  m_lastSettings = currentSettings();
  if (m_live->isChecked() && deviceInClosedLoop() && !m_accepted.empty() && source != m_estimator) {
    m_retune.start();
  }
  updateButtons();
}

bool ControlPage::undo() {
  if (m_undo.empty()) return false;
  const Accepted previous = m_undo.back();
  m_undo.pop_back();
  applyToWidgets(previous.mpc, previous.estimator);
  m_lastSettings = previous;
  m_lastEdited = nullptr;
  if (m_live->isChecked() && deviceInClosedLoop() && !m_accepted.empty()) m_retune.start();
  setStatus(tr("Undone: the settings before the last edit are back."), false);
  updateButtons();
  return true;
}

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
  m_retune.stop();
  m_expectInfo = false;
  m_deviceCheck = {};
  m_deviceCheckLabel->clear();
  if (link != nullptr) {
    connect(link, &app::DeviceLink::telemetryReceived, this, [this](const protocol::Telemetry& t) {
      if (t.mode != m_deviceMode) {
        m_deviceMode = t.mode;
        updateButtons();
      }
    });
    connect(link, &app::DeviceLink::helloReceived, this, [this] { updateButtons(); });
    connect(link, &app::DeviceLink::controllerInfoReceived, this, &ControlPage::onControllerInfo);
    connect(link, &app::DeviceLink::stateChanged, this, [this] { updateButtons(); });
  }
  updateButtons();
}

bool ControlPage::deviceInClosedLoop() const {
  return m_link != nullptr && m_link->state() == app::DeviceLink::State::Connected &&
         m_deviceMode == protocol::Mode::kClosedLoop;
}

double ControlPage::deviceTs() const {
  if (const double reported = app::reportedControlPeriodS(m_link); reported > 0) return reported;
  if (m_workspace.model() != nullptr && m_workspace.model()->ts > 0) return m_workspace.model()->ts;
  return app::firmwareControlPeriodS();
}

bool ControlPage::validate(const protocol::SetMpc& m, QString& error) const {
  const auto n = [](double v) { return QString::number(v, 'g', 6); };
  if (m_np->value() < 1 || m_np->value() > protocol::kMaxNp) {
    error = tr("Np must be 1..%1 samples (got %2)").arg(protocol::kMaxNp).arg(m_np->value());
  } else if (m_nc->value() < 1 || m_nc->value() > m_np->value() ||
             m_nc->value() > protocol::kMaxNc) {
    error = tr("Nc must be 1..min(Np, %1) samples (got Nc %2 with Np %3)")
                .arg(protocol::kMaxNc)
                .arg(m_nc->value())
                .arg(m_np->value());
  } else if (!(m.rWeight > 0)) {
    error = tr("R must be > 0 (got %1)").arg(n(m.rWeight));
  } else if (m.outputWeight[0] < 0) {
    error = tr("the position weight must be >= 0 (got %1)").arg(n(m.outputWeight[0]));
  } else if (m.outputWeight[1] < 0) {
    error = tr("the speed weight must be >= 0 (got %1)").arg(n(m.outputWeight[1]));
  } else if (!(m.outputWeight[0] > 0) && !(m.outputWeight[1] > 0)) {
    error = tr("at least one output weight (position, speed) must be > 0");
  } else if (m.uMin < -protocol::kMaxDuty || m.uMax > protocol::kMaxDuty) {
    error = tr("duty limits must be within ±100 % (got %1 .. %2 %)").arg(n(m.uMin), n(m.uMax));
  } else if (!(m.uMin < m.uMax)) {
    error = tr("duty min (%1 %) must be below duty max (%2 %)").arg(n(m.uMin), n(m.uMax));
  } else if (!(m.duMin < 0)) {
    error = tr("Δu min must be < 0 %/sample (got %1)").arg(n(m.duMin));
  } else if (!(m.duMax > 0)) {
    error = tr("Δu max must be > 0 %/sample (got %1)").arg(n(m.duMax));
  } else if ((m.flags & protocol::SetMpc::kFlagOutputBounds) != 0 && !(m.yMin[0] < m.yMax[0])) {
    error =
        tr("position min (%1 m) must be below position max (%2 m)").arg(n(m.yMin[0]), n(m.yMax[0]));
  } else if (m_workspace.model() == nullptr) {
    error = tr("no model: identify one on the Identify page (or load one) first");
  } else {
    return true;
  }
  return false;
}

bool ControlPage::design(QString* errorOut) {
  QString error;
  const auto fail = [&](const QString& e) {
    setStatus(tr("Design refused: %1.").arg(e), true);
    if (errorOut) *errorOut = e;
    return false;
  };
  const protocol::SetMpc m = mpcSettings();
  const protocol::SetEstimator est = estimatorSettings();
  if (!validate(m, error)) return fail(error);
  ident::ModelFile file = *m_workspace.model();
  file.ts = deviceTs();
  const auto discrete = file.discrete();
  if (!discrete.ok())
    return fail(tr("the model cannot be discretised: %1")
                    .arg(QString::fromStdString(discrete.error().message)));
  const model::StateSpaceXd& d = discrete.value();
  app::ControllerFile out;
  if (const auto s = app::workflow::designController(d, m, out); !s.ok()) return fail(s.message);

  // Previews: the linear model (the design's own view) and the rig (what the device will do).
  QJsonObject preview;
  const struct {
    const char* name;
    protocol::ReferenceKind kind;
    double duration;
    QCustomPlot* plot;
  } runs[] = {{"step", protocol::ReferenceKind::kStep, kStepPreviewS, m_stepPlot},
              {"sine", protocol::ReferenceKind::kSine, kSinePreviewS, m_sinePlot}};
  double itMax = 0, solveMaxUs = 0;
  QString rigError;
  for (const auto& r : runs) {
    const protocol::SetReference ref = previewReference(r.kind);
    signal::ReferenceSpec<double> spec;
    spec.kind = r.kind == protocol::ReferenceKind::kSine ? signal::ReferenceKind::kSine
                                                         : signal::ReferenceKind::kStep;
    spec.amplitude = ref.amplitude;
    spec.period = ref.period;
    mpc::ClosedLoopOptions opt;
    opt.duration = r.duration;
    opt.preview = (m.flags & protocol::SetMpc::kFlagReferencePreview) != 0;
    opt.input_offset = file.input_offset;
    mpc::ClosedLoopTrace trace;
    if (const Status s = mpc::simulateClosedLoop(d, protocol::mpcConfigFrom<mpc::HostMpc::Config>(m, d.ny()), spec, opt, trace);
        !s.ok()) {
      return fail(tr("model preview: %1").arg(QString::fromLatin1(s.message)));
    }
    // Scored as app::workflow::simulateOnModel scores it, here with the position limits too.
    std::vector<protocol::Telemetry> modelRun(trace.t.size());
    for (std::size_t k = 0; k < modelRun.size(); ++k) {
      modelRun[k].measuredPosition = static_cast<float>(trace.position[k]);
      modelRun[k].estimatedPosition = static_cast<float>(trace.position[k]);
      modelRun[k].reference = static_cast<float>(trace.reference[k]);
      modelRun[k].qpIterations = static_cast<std::uint16_t>(trace.solveIterations[k]);
    }
    const QJsonObject modelMetrics = app::workflow::trackingMetrics(modelRun, ref, d.ts);
    // The connected device decides in the end (its firmware may differ from the logic built
    // here), so a refusal in the rig preview is a warning, not a refusal of the design.
    app::RigPreview rigRun = app::previewOnRig(d, m, est, ref, r.duration);
    if (!rigRun.ok()) {
      rigError = rigRun.fault ? tr("%1: %2").arg(rigRun.error, faultName(*rigRun.fault))
                              : rigRun.error;
      rigRun.samples.clear();
    }
    const std::vector<protocol::Telemetry>& rig = rigRun.samples;
    const QJsonObject rigMetrics = app::workflow::trackingMetrics(rig, ref, d.ts);
    preview[QStringLiteral("model_%1").arg(QLatin1String(r.name))] = modelMetrics;
    if (!rig.empty()) preview[QStringLiteral("device_%1").arg(QLatin1String(r.name))] = rigMetrics;
    itMax = std::max(itMax, rigMetrics["qp_iterations_max"].toDouble());
    solveMaxUs = std::max(solveMaxUs, rigMetrics["solve_time_us_max"].toDouble());
    const QVector<double> t(trace.t.begin(), trace.t.end());
    QVector<double> encoder, estimate;
    for (std::size_t k = 0; k < rig.size() && k < trace.t.size(); ++k) {
      encoder << rig[k].measuredPosition;
      estimate << rig[k].estimatedPosition;
    }
    r.plot->graph(0)->setData(t, QVector<double>(trace.reference.begin(), trace.reference.end()),
                              true);
    r.plot->graph(1)->setData(t, QVector<double>(trace.position.begin(), trace.position.end()),
                              true);
    r.plot->graph(2)->setData(t.first(encoder.size()), encoder, true);
    r.plot->graph(3)->setData(t.first(estimate.size()), estimate, true);
    r.plot->rescaleAxes();
    r.plot->replot();
  }
  if (!rigError.isEmpty()) preview["device_error"] = rigError;
  // What the device cannot apply of the model (its input offset): the rig preview runs the
  // device logic as it is, so its estimate shows the consequence; say why.
  const QStringList limits = app::workflow::deviceModelLimits(file);
  if (!limits.isEmpty()) preview["device_limits"] = QJsonArray::fromStringList(limits);
  m_design = out;
  m_previewMetricsByRun = preview;

  m_gains->setText(tr("Ky = %1\nKmpc = %2\n%3 constraints, Ts %4 s")
                       .arg(vectorText(out.ky), vectorText(out.kmpc))
                       .arg(out.constraints)
                       .arg(d.ts));
  const auto line = [&](const char* key, const QString& label) {
    const QJsonObject p = preview[QLatin1String(key)].toObject();
    if (p.isEmpty()) return tr("%1: —").arg(label);
    if (p.contains("final_error_m")) {
      return tr("%1: final error %2 m, overshoot %3 %, settling %4 s")
          .arg(label, QString::number(p["final_error_m"].toDouble(), 'f', 3),
               QString::number(p["overshoot_percent"].toDouble(), 'f', 1),
               QString::number(p["settling_time_s"].toDouble(), 'f', 2));
    }
    return tr("%1: RMS error %2 m, max %3 m")
        .arg(label, QString::number(p["rms_error_m"].toDouble(), 'f', 3),
             QString::number(p["max_error_m"].toDouble(), 'f', 3));
  };
  m_previewMetrics->setText(
      QStringList{line("model_step", tr("Step on the model")),
                  line("device_step", tr("Step on the rig (encoder)")),
                  line("model_sine", tr("Sine on the model")),
                  line("device_sine", tr("Sine on the rig (encoder)"))}
          .join(QLatin1Char('\n')) +
      (rigError.isEmpty() ? QString() : tr("\nRig preview: %1").arg(rigError)) +
      (limits.isEmpty() ? QString() : tr("\nWarning: %1").arg(limits.join(QStringLiteral("; ")))));
  // Multiply-adds of one step: predictions F·xa, the free response projected on Φ, and the
  // worst Hildreth sweep count over all constraint rows.
  const int nAug = d.nx() + d.ny();
  const int rows = out.constraints;
  const double macs = static_cast<double>(m.np) * d.ny() * nAug +
                      static_cast<double>(m.nc) * m.np * d.ny() + itMax * rows * rows +
                      static_cast<double>(rows) * (m.nc + nAug);
  m_solveTime->setText(tr("Solve time: estimated %1 µs on the STM32F407 at most (%2 QP sweeps "
                          "over %3 rows in the rig preview); %4 µs measured on this PC.")
                           .arg(macs * kCyclesPerMac / kMcuHz * 1e6, 0, 'f', 0)
                           .arg(itMax)
                           .arg(rows)
                           .arg(solveMaxUs, 0, 'f', 0));
  setStatus(
      !rigError.isEmpty()
          ? tr("Designed, but the device logic refused it in the rig preview: %1.").arg(rigError)
      : !limits.isEmpty()
          ? tr("Designed (not sent yet); %1.").arg(limits.join(QStringLiteral("; ")))
          : tr("Designed (not sent yet)."),
      !rigError.isEmpty() || !limits.isEmpty());
  if (errorOut) errorOut->clear();
  updateButtons();
  return true;
}

bool ControlPage::upload(QString* errorOut) {
  QString error;
  const auto fail = [&](const QString& e) {
    setStatus(tr("Not uploaded: %1.").arg(e), true);
    if (errorOut) *errorOut = e;
    return false;
  };
  if (m_sequence != nullptr) return fail(tr("the device has not answered the last upload yet"));
  if (m_link == nullptr || m_link->state() != app::DeviceLink::State::Connected) {
    return fail(tr("no device connected (Connect page)"));
  }
  if (deviceInClosedLoop()) {
    return fail(
        tr("the device runs closed loop; stop the run first (edits of weights, R and "
           "limits are sent live)"));
  }
  if (!design(&error)) {
    if (errorOut) *errorOut = error;
    return false;  // design() has shown why
  }
  if (!sendToDevice(Send::kUpload, currentSettings(), error)) return fail(error);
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
  m_retune.stop();
  const Accepted previous = m_accepted[m_accepted.size() - 2];
  m_undo.push_back(m_lastSettings);
  applyToWidgets(previous.mpc, previous.estimator);
  m_lastSettings = previous;
  m_lastEdited = nullptr;
  QString error;
  if (!sendToDevice(Send::kRevert, previous, error))
    setStatus(tr("Revert failed: %1.").arg(error), true);
  updateButtons();
}

void ControlPage::sendRetune() {
  if (!deviceInClosedLoop() || m_accepted.empty()) return;
  if (m_sequence != nullptr) {
    m_retuneAgain = true;  // sent when the device has answered the one in flight
    return;
  }
  const protocol::SetMpc m = mpcSettings();
  QString error;
  if (!validate(m, error)) {
    setStatus(tr("Live retune not sent: %1.").arg(error), true);
    return;
  }
  if (m == m_accepted.back().mpc) return;  // already running
  Accepted next = m_accepted.back();
  next.mpc = m;  // the estimator cannot change in closed loop
  if (!sendToDevice(Send::kRetune, next, error))
    setStatus(tr("Live retune failed: %1.").arg(error), true);
}

bool ControlPage::sendToDevice(Send what, const Accepted& design, QString& error) {
  if (m_link == nullptr) {
    error = tr("no device connected");
    return false;
  }
  if (m_workspace.model() == nullptr) {
    error = tr("no model: fit or load one on the Identify page");
    return false;
  }
  ident::ModelFile file = *m_workspace.model();
  file.ts = deviceTs();
  const auto discrete = file.discrete();
  if (!discrete.ok()) {
    error = QString::fromStdString(discrete.error().message);
    return false;
  }
  Accepted sent = design;
  if (const auto s = app::workflow::designController(discrete.value(), design.mpc, sent.design);
      !s.ok()) {
    error = s.message;
    return false;
  }
  auto* seq = new app::CommandSequence(m_link, this);
  const bool mpcOnly = what == Send::kRetune || (what == Send::kRevert && deviceInClosedLoop());
  if (!mpcOnly) seq->add(protocol::setModelFrom(discrete.value()));
  seq->add(design.mpc);
  if (!mpcOnly) seq->add(design.estimator);
  connect(seq, &app::CommandSequence::completed, this, [this] { onSequenceDone(true, QString()); });
  connect(seq, &app::CommandSequence::failed, this,
          [this](const QString& m) { onSequenceDone(false, m); });
  // CONTROLLER_INFO follows the ACK of SET_MPC at once; a later ACK means it was lost.
  connect(seq, &app::CommandSequence::commandAcked, this, [this](const QString& name) {
    m_expectInfo = name == messageName(static_cast<std::uint8_t>(protocol::MessageType::kSetMpc));
  });
  m_sequence = seq;
  m_sending = what;
  m_inFlight = sent;
  m_expectInfo = false;
  if (!seq->start(error)) {
    m_sequence = nullptr;
    delete seq;
    return false;
  }
  setStatus(what == Send::kRetune ? tr("Live retune sent…") : tr("Sending to the device…"), false);
  updateButtons();
  return true;
}

void ControlPage::onSequenceDone(bool ok, const QString& message) {
  m_sequence->deleteLater();
  m_sequence = nullptr;
  QString text;
  if (ok) {
    if (m_sending == Send::kRevert) {
      m_accepted.pop_back();
    } else {
      m_accepted.push_back(m_inFlight);
    }
    m_applying = true;  // our own acceptance: the widgets already show it
    m_workspace.setController(m_inFlight.mpc, m_inFlight.estimator);
    m_applying = false;
    const QString what = m_sending == Send::kUpload   ? tr("uploaded")
                         : m_sending == Send::kRetune ? tr("live retune")
                                                      : tr("reverted to last good");
    saveController(m_inFlight, what);
    text =
        tr("Accepted by the device (%1): Np %2, Nc %3, R %4, weights %5 / %6, Δu %7..%8 %/sample.")
            .arg(what)
            .arg(m_inFlight.mpc.np)
            .arg(m_inFlight.mpc.nc)
            .arg(m_inFlight.mpc.rWeight)
            .arg(m_inFlight.mpc.outputWeight[0])
            .arg(m_inFlight.mpc.outputWeight[1])
            .arg(m_inFlight.mpc.duMin)
            .arg(m_inFlight.mpc.duMax);
    if (m_workspace.model() != nullptr) {
      const QStringList limits = app::workflow::deviceModelLimits(*m_workspace.model());
      if (!limits.isEmpty()) text += tr(" Warning: %1.").arg(limits.join(QStringLiteral("; ")));
    }
  } else {
    text = tr("%1; the previous controller stays on the device.").arg(message);
  }
  setStatus(text, !ok);
  updateButtons();
  emit deviceAnswered(ok, ok ? text : message);
  if (m_retuneAgain) {
    m_retuneAgain = false;
    m_retune.start();
  }
}

void ControlPage::saveController(const Accepted& design, const QString& summary) {
  // The design of what was sent, so the file and the device agree even if the Workspace's
  // model changed while the device answered.
  if (design.design.ky.empty()) return;
  app::ControllerFile file = design.design;
  file.estimator = design.estimator;
  file.model = m_workspace.modelPath();
  const QString path = m_workspace.newPath(QStringLiteral("controller"), QStringLiteral("mpc"),
                                           QStringLiteral("json"));
  QString error;
  if (path.isEmpty() || !app::writeControllerFile(file, path, error)) {
    setStatus(tr("The controller could not be saved in the session (%1).").arg(error.isEmpty() ? path : error), true);
    return;
  }
  m_applying = true;  // the session reload this may cause is our own controller
  if (!m_workspace.addFile(QStringLiteral("controller"), path, summary, error)) {
    setStatus(tr("The controller could not be registered in the session: %1").arg(error), true);
  }
  m_applying = false;
}

void ControlPage::setStatus(const QString& text, bool error) {
  m_status->setText(text);
  m_status->setStyleSheet(error ? QStringLiteral("color: #d55e00;") : QString());
}

void ControlPage::updateButtons() {
  const bool connected = m_link != nullptr && m_link->state() == app::DeviceLink::State::Connected;
  m_ts->setText(m_link != nullptr && m_link->hasDeviceInfo()
                    ? tr("%1 s (device)").arg(deviceTs())
                    : tr("%1 s (model; connect for the device's)").arg(deviceTs()));
  m_designButton->setEnabled(m_workspace.model() != nullptr);
  m_uploadButton->setEnabled(connected && m_sequence == nullptr && m_workspace.model() != nullptr);
  m_revertButton->setEnabled(connected && m_sequence == nullptr && m_accepted.size() >= 2);
  m_undoButton->setEnabled(!m_undo.empty());
}

void ControlPage::onControllerInfo(const protocol::ControllerInfo& info) {
  if (!m_expectInfo) return;  // e.g. after SET_MODEL, still with the previous MPC
  m_expectInfo = false;
  const Accepted& d = m_inFlight;  // the SET_MPC the device just accepted
  const bool sizes = info.nx + info.ny == static_cast<int>(d.design.kmpc.size()) &&
                     info.ny == static_cast<int>(d.design.ky.size());
  const bool horizons = info.np == d.mpc.np && info.nc == d.mpc.nc;
  double largest = 0, diff = 0;
  if (sizes) {
    for (std::size_t i = 0; i < d.design.ky.size(); ++i) {
      largest = std::max(largest, std::abs(d.design.ky[i]));
      diff = std::max(diff, std::abs(d.design.ky[i] - info.ky[i]));
    }
    for (std::size_t i = 0; i < d.design.kmpc.size(); ++i) {
      largest = std::max(largest, std::abs(d.design.kmpc[i]));
      diff = std::max(diff, std::abs(d.design.kmpc[i] - info.kmpc[i]));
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
    m_deviceCheckLabel->setText(tr("Device gains match the design (largest difference %1 of the "
                                   "largest gain; Np %2, Nc %3, %4 constraints).")
                                    .arg(relative, 0, 'g', 2)
                                    .arg(info.np)
                                    .arg(info.nc)
                                    .arg(info.constraints));
    m_deviceCheckLabel->setStyleSheet(QString());
  } else {
    m_deviceCheckLabel->setText(
        !sizes ? tr("MISMATCH: the device's controller has %1 states and %2 outputs, the design %3 "
                    "gains.")
                     .arg(info.nx)
                     .arg(info.ny)
                     .arg(d.design.kmpc.size())
        : !horizons
            ? tr("MISMATCH: the device runs Np %1, Nc %2; the design has Np %3, Nc %4.")
                  .arg(info.np)
                  .arg(info.nc)
                  .arg(d.mpc.np)
                  .arg(d.mpc.nc)
            : tr("MISMATCH: the device's gains differ from the design by %1 of the largest gain.")
                  .arg(relative, 0, 'g', 2));
    m_deviceCheckLabel->setStyleSheet(QStringLiteral("color: #d55e00;"));
  }
}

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
  settings.setValue(QStringLiteral("control/liveTuning"), m_live->isChecked());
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
  m_live->setChecked(settings.value(QStringLiteral("control/liveTuning"), true).toBool());
  m_applying = was;
  m_lastSettings = currentSettings();
  m_lastEdited = nullptr;
}

protocol::SetMpc ControlPage::acceptedMpc() const {
  return m_accepted.empty() ? protocol::SetMpc{} : m_accepted.back().mpc;
}

}  // namespace motorlab::ui
