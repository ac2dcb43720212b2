#include "ui/pages/experiment_page.hpp"

#include <qcustomplot.h>
#include <QComboBox>
#include <QDir>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFormLayout>
#include <QGroupBox>
#include <QGridLayout>
#include <QHBoxLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>
#include <QSpinBox>
#include <QVBoxLayout>
#include <algorithm>
#include <climits>
#include <cmath>

#include "app/link/control_period.hpp"
#include "app/workflow/estimator_fits.hpp"
#include "core/protocol/core_config.hpp"
#include "core/signal/excitation.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/protocol_text.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/progress_eta.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

namespace {

struct KindInfo {
  protocol::ExcitationKind kind;
  const char* label;
  const char* stem;  // recording file name
};
constexpr KindInfo kKinds[] = {
    {protocol::ExcitationKind::kRandomPwm, QT_TRANSLATE_NOOP("ExperimentPage", "Random PWM"),
     "random-pwm"},
    {protocol::ExcitationKind::kPrbs, QT_TRANSLATE_NOOP("ExperimentPage", "PRBS"), "prbs"},
    {protocol::ExcitationKind::kChirp, QT_TRANSLATE_NOOP("ExperimentPage", "Chirp"), "chirp"},
    {protocol::ExcitationKind::kMultisine, QT_TRANSLATE_NOOP("ExperimentPage", "Multisine"),
     "multisine"},
    {protocol::ExcitationKind::kSteps, QT_TRANSLATE_NOOP("ExperimentPage", "Steps"), "steps"},
    {protocol::ExcitationKind::kAlternatingSteps,
     QT_TRANSLATE_NOOP("ExperimentPage", "Alternating steps"), "alternating-steps"},
};
static_assert(std::size(kKinds) == static_cast<std::size_t>(protocol::ExcitationKind::kCount));

QDoubleSpinBox* doubleSpin(QWidget* parent, const char* name, double lo, double hi, int decimals,
                           const QString& suffix, double value, const QString& tip) {
  auto* s = new QDoubleSpinBox(parent);
  s->setObjectName(QString::fromLatin1(name));
  s->setRange(lo, hi);
  s->setDecimals(decimals);
  s->setSuffix(suffix);
  s->setValue(value);
  s->setToolTip(tip);
  s->setKeyboardTracking(false);
  return s;
}

QSpinBox* intSpin(QWidget* parent, const char* name, int lo, int hi, const QString& suffix,
                  int value, const QString& tip) {
  auto* s = new QSpinBox(parent);
  s->setObjectName(QString::fromLatin1(name));
  s->setRange(lo, hi);
  s->setSuffix(suffix);
  s->setValue(value);
  s->setToolTip(tip);
  s->setKeyboardTracking(false);
  return s;
}

}  // namespace

ExperimentPage::ExperimentPage(LinkManager& links, Workspace& workspace, QWidget* parent)
    : QWidget(parent), m_links(links), m_workspace(workspace) {
  qRegisterMetaType<motorlab::app::RunOutcome>();
  buildUi();
  connect(&m_links, &LinkManager::linkChanged, this, &ExperimentPage::onLinkChanged);
  connect(&m_watchdog, &QTimer::timeout, this, &ExperimentPage::onWatchdog);
  m_watchdog.start(100);
  onLinkChanged(m_links.link());
  updateFieldStates();
  updatePreview();
}

ExperimentPage::~ExperimentPage() {
  // Whatever else goes, the motor does not keep running on a page that is gone.
  if (m_run && m_run->isRunning()) {
    m_run->blockSignals(true);
    m_run->abort();
  }
}

void ExperimentPage::buildUi() {
  // The frequency spins reach the firmware's Nyquist frequency; the checks use the device's.
  const double firmwareNyquistHz = 0.5 / app::firmwareControlPeriodS();
  auto* outer = new QHBoxLayout(this);

  // --- Left column: design, limits, run ----------------------------------------------------
  auto* left = new QVBoxLayout;
  auto* design = new QGroupBox(tr("Excitation"), this);
  auto* form = new QFormLayout(design);
  m_form = form;
  m_preset = new QComboBox(design);
  m_preset->setObjectName(QStringLiteral("presetCombo"));
  m_preset->addItem(tr("Custom"));
  const auto runs = app::workflow::identificationRuns();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    m_preset->addItem(tr("Identification %1/%2: %3").arg(i + 1).arg(runs.size()).arg(runs[i].name),
                      runs[i].name);
    m_preset->setItemData(m_preset->count() - 1, runs[i].description, Qt::ToolTipRole);
  }
  m_preset->setToolTip(
      tr("The identification experiment, one run each (core/sim's, the replication's): random "
         "PWM for the linear fit, then the friction map and the dead band staircases for the "
         "friction-aware fit and the armature (the friction and current estimators). Each "
         "recording is named after its run, so the Identify page finds them. The friction map "
         "alternates direction every two levels, so it stays within a few metres of its start "
         "(2.3 m on the default rig, 4.5 m on cart_18v) inside the default 10 m window."));
  form->addRow(tr("Preset:"), m_preset);
  m_kind = new QComboBox(design);
  m_kind->setObjectName(QStringLiteral("kindCombo"));
  for (const KindInfo& k : kKinds) m_kind->addItem(tr(k.label), static_cast<int>(k.kind));
  m_kind->setToolTip(
      tr("Random PWM (the paper's): random levels held for random times; PRBS: ±amplitude "
         "maximum-length sequence; chirp: linear sweep f0 → f1; multisine: harmonics of "
         "1/period up to f1; steps: a staircase up and down; alternating steps: pairs of "
         "levels alternating in sign, growing to ±amplitude and back (a friction map within a "
         "short travel)"));
  form->addRow(tr("Kind:"), m_kind);
  m_amplitude = doubleSpin(design, "amplitudeSpin", 0, 100, 1, QStringLiteral(" %"), 60,
                           tr("Largest |u| [duty %]"));
  form->addRow(tr("Amplitude:"), m_amplitude);
  m_minAmplitude = doubleSpin(
      design, "minAmplitudeSpin", 0, 100, 1, QStringLiteral(" %"), 40,
      tr("Random PWM: smallest |u| [duty %]. It must clear the dead band (2 %) and the "
         "stiction; levels close to the amplitude keep friction a near-constant gain loss "
         "that a linear model fits"));
  form->addRow(tr("Min amplitude:"), m_minAmplitude);
  m_offset = doubleSpin(design, "offsetSpin", -100, 100, 1, QStringLiteral(" %"), 0,
                        tr("Added to every sample [duty %]; a non-zero mean makes the "
                           "position drift"));
  form->addRow(tr("Offset:"), m_offset);
  m_holdMin = intSpin(design, "holdMinSpin", 1, 65535, tr(" samples"), 5,
                      tr("Random PWM: shortest hold; PRBS: the clock; steps: each level's "
                         "hold [samples of 20 ms]"));
  form->addRow(tr("Hold min:"), m_holdMin);
  m_holdMax = intSpin(design, "holdMaxSpin", 1, 65535, tr(" samples"), 25,
                      tr("Random PWM: longest hold [samples of 20 ms]"));
  form->addRow(tr("Hold max:"), m_holdMax);
  m_prbsOrder = intSpin(design, "prbsOrderSpin", protocol::StartExcitation::kMinPrbsOrder,
                        protocol::StartExcitation::kMaxPrbsOrder, QString(), 9,
                        tr("PRBS register length n: the sequence repeats after 2ⁿ − 1 clocks"));
  form->addRow(tr("PRBS order:"), m_prbsOrder);
  m_f0 = doubleSpin(design, "f0Spin", 0, firmwareNyquistHz, 2, QStringLiteral(" Hz"), 0.1,
                    tr("Chirp start frequency [Hz], below the 25 Hz Nyquist frequency"));
  form->addRow(tr("Chirp f0:"), m_f0);
  m_f1 = doubleSpin(design, "f1Spin", 0, firmwareNyquistHz, 2, QStringLiteral(" Hz"), 5,
                    tr("Chirp end frequency; multisine highest harmonic [Hz], below 25 Hz"));
  form->addRow(tr("f1:"), m_f1);
  m_period = doubleSpin(design, "periodSpin", 0.1, 600, 2, QStringLiteral(" s"), 10,
                        tr("Multisine period [s]: the base frequency is 1/period"));
  form->addRow(tr("Period:"), m_period);
  m_steps = intSpin(design, "stepsSpin", 1, 100, QString(), 5,
                    tr("Staircase levels on each side of zero"));
  form->addRow(tr("Steps:"), m_steps);
  m_duration = doubleSpin(design, "durationSpin", 0.1, 3600, 1, QStringLiteral(" s"), 60,
                          tr("Length of the experiment [s] (50 samples per second)"));
  form->addRow(tr("Duration:"), m_duration);
  m_seed = intSpin(design, "seedSpin", 0, INT_MAX, QString(), 1,
                   tr("PRNG seed: the same seed gives the same sequence on host and device"));
  form->addRow(tr("Seed:"), m_seed);
  left->addWidget(design);

  auto* safety = new QGroupBox(tr("Safety limits"), this);
  auto* safetyForm = new QFormLayout(safety);
  m_dutyCap = doubleSpin(safety, "dutyCapSpin", 1, 100, 1, QStringLiteral(" %"), 80,
                         tr("Largest |offset| + amplitude this page sends [duty %]"));
  safetyForm->addRow(tr("Duty cap:"), m_dutyCap);
  m_positionLimit =
      doubleSpin(safety, "positionLimitSpin", 0, 1000, 2, QStringLiteral(" m"), 20,
                 tr("Soft |position| limit [m] from the start of the run: beyond it the "
                    "device stops the motor and reports a fault; 0 = none"));
  safetyForm->addRow(tr("Position limit:"), m_positionLimit);
  left->addWidget(safety);

  left->addStretch(1);
  outer->addLayout(left, 0);

  // --- Right column: the run (its actions and outcome first), preview and live scopes ------
  auto* right = new QVBoxLayout;
  auto* runRow = new QHBoxLayout;
  m_runButton = new QPushButton(tr("Run"), this);
  m_runButton->setObjectName(QStringLiteral("runButton"));
  m_runButton->setToolTip(tr("Send the excitation and record it into the session (Ctrl+R)"));
  m_runButton->setShortcut(QKeySequence(Qt::CTRL | Qt::Key_R));
  m_abortButton = new QPushButton(tr("Abort"), this);
  m_abortButton->setObjectName(QStringLiteral("abortButton"));
  m_abortButton->setToolTip(tr("Stop the motor and end the run; the rows so far are kept"));
  m_progress = new QProgressBar(this);
  m_progress->setObjectName(QStringLiteral("runProgress"));
  m_progress->setRange(0, 1000);
  m_progress->setValue(0);
  m_progress->setFormat(QStringLiteral("%p %"));
  m_progress->setToolTip(tr("Samples recorded of the planned duration, and the time left"));
  m_eta = std::make_unique<ProgressEta>(m_progress);
  runRow->addWidget(m_runButton);
  runRow->addWidget(m_abortButton);
  runRow->addWidget(m_progress, 1);
  right->addLayout(runRow);
  m_status = new QLabel(tr("Ready."), this);
  m_status->setObjectName(QStringLiteral("statusLabel"));
  m_status->setWordWrap(true);
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  right->addWidget(m_status);
  m_motor = new QLabel(this);
  m_motor->setObjectName(QStringLiteral("motorLabel"));
  m_motor->setWordWrap(true);
  m_motor->setToolTip(tr("The device's mode and duty [%] from its telemetry"));
  right->addWidget(m_motor);
  m_previewLabel = new QLabel(this);
  m_previewLabel->setObjectName(QStringLiteral("previewLabel"));
  m_previewLabel->setWordWrap(true);
  right->addWidget(m_previewLabel);
  m_previewPlot = new PalettePlot(this);
  m_previewPlot->setObjectName(QStringLiteral("previewPlot"));
  m_previewPlot->setMinimumHeight(90);
  m_previewPlot->setToolTip(tr("The duty [%] the device will play, sample for sample"));
  m_previewPlot->addGraph();
  m_previewPlot->graph(0)->setPen(seriesPen(SeriesKind::kDuty));
  m_previewPlot->graph(0)->setLineStyle(QCPGraph::lsStepLeft);
  m_previewPlot->xAxis->setLabel(tr("time [s]"));
  m_previewPlot->yAxis->setLabel(tr("duty [%]"));
  m_previewPlot->setInteractions(QCP::iRangeDrag | QCP::iRangeZoom);

  m_dutyScope = new ScopeWidget(tr("Duty"), tr("duty [%]"), this);
  m_dutyScope->setObjectName(QStringLiteral("experimentDutyScope"));
  m_dutyScope->addChannel(tr("u"), QStringLiteral("%"), seriesPen(SeriesKind::kDuty));
  m_positionScope = new ScopeWidget(tr("Position"), tr("position [m]"), this);
  m_positionScope->setObjectName(QStringLiteral("experimentPositionScope"));
  m_positionScope->addChannel(tr("encoder"), QStringLiteral("m"), seriesPen(SeriesKind::kEncoder));
  m_speedScope = new ScopeWidget(tr("Speed"), tr("speed [m/s]"), this);
  m_speedScope->setObjectName(QStringLiteral("experimentSpeedScope"));
  m_speedScope->addChannel(tr("encoder"), QStringLiteral("m/s"), seriesPen(SeriesKind::kEncoder));
  // The plan beside what the device plays, the position and speed it makes below.
  auto* plots = new QGridLayout;
  plots->addWidget(m_previewPlot, 0, 0);
  plots->addWidget(m_dutyScope, 0, 1);
  plots->addWidget(m_positionScope, 1, 0);
  plots->addWidget(m_speedScope, 1, 1);
  right->addLayout(plots, 1);
  outer->addLayout(right, 1);

  connect(m_preset, qOverload<int>(&QComboBox::activated), this, [this](int i) {
    if (i > 0) applyPreset(m_preset->itemData(i).toString());
  });
  // Every field change re-validates and re-draws the preview.
  connect(m_kind, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int) {
    updateFieldStates();
    updatePreview();
  });
  for (QDoubleSpinBox* s : {m_amplitude, m_minAmplitude, m_offset, m_f0, m_f1, m_period, m_duration,
                            m_dutyCap, m_positionLimit})
    connect(s, qOverload<double>(&QDoubleSpinBox::valueChanged), this, [this] { updatePreview(); });
  for (QSpinBox* s : {m_holdMin, m_holdMax, m_prbsOrder, m_steps, m_seed})
    connect(s, qOverload<int>(&QSpinBox::valueChanged), this, [this] { updatePreview(); });
  connect(m_runButton, &QPushButton::clicked, this, [this] { startExperiment(); });
  connect(m_abortButton, &QPushButton::clicked, this, &ExperimentPage::abort);
}

bool ExperimentPage::presetMatches() const {
  protocol::StartExcitation now = excitation();
  for (const app::workflow::ExperimentRun& r : app::workflow::identificationRuns()) {
    if (r.name != preset()) continue;
    protocol::StartExcitation ex = r.excitation;
    ex.positionLimit = now.positionLimit;
    // The fields the kind does not use are the page's, not the preset's.
    if (ex.kind != protocol::ExcitationKind::kRandomPwm) {
      ex.holdMax = now.holdMax;
      ex.minAmplitude = now.minAmplitude;
      ex.seed = now.seed;
    }
    ex.prbsOrder = now.prbsOrder;
    ex.f0 = now.f0;
    ex.f1 = now.f1;
    ex.period = now.period;
    if (ex.kind != protocol::ExcitationKind::kSteps &&
        ex.kind != protocol::ExcitationKind::kAlternatingSteps)
      ex.steps = now.steps;
    // The duration spin shows tenths of a second: 19.2 s is not the float the preset computed.
    if (std::abs(ex.duration - now.duration) < 0.05f) ex.duration = now.duration;
    return ex == now;
  }
  return false;
}

protocol::StartExcitation ExperimentPage::excitation() const {
  protocol::StartExcitation m;
  m.kind = static_cast<protocol::ExcitationKind>(m_kind->currentData().toInt());
  m.seed = static_cast<std::uint32_t>(m_seed->value());
  m.duration = static_cast<float>(m_duration->value());
  m.amplitude = static_cast<float>(m_amplitude->value());
  m.minAmplitude = static_cast<float>(m_minAmplitude->value());
  m.offset = static_cast<float>(m_offset->value());
  m.holdMin = static_cast<std::uint16_t>(m_holdMin->value());
  m.holdMax = static_cast<std::uint16_t>(m_holdMax->value());
  m.prbsOrder = static_cast<std::uint8_t>(m_prbsOrder->value());
  m.f0 = static_cast<float>(m_f0->value());
  m.f1 = static_cast<float>(m_f1->value());
  m.period = static_cast<float>(m_period->value());
  m.steps = static_cast<std::uint8_t>(m_steps->value());
  m.positionLimit = static_cast<float>(m_positionLimit->value());
  if (m.kind != protocol::ExcitationKind::kRandomPwm) {
    // The message checks these for every kind; only random PWM uses them.
    m.holdMax = std::max(m.holdMax, m.holdMin);
    m.minAmplitude = std::min(m.minAmplitude, m.amplitude);
  }
  return m;
}

void ExperimentPage::setExcitation(const protocol::StartExcitation& m) {
  m_kind->setCurrentIndex(std::max(0, m_kind->findData(static_cast<int>(m.kind))));
  m_seed->setValue(static_cast<int>(std::min<std::uint32_t>(m.seed, INT_MAX)));
  m_duration->setValue(m.duration);
  m_amplitude->setValue(m.amplitude);
  m_minAmplitude->setValue(m.minAmplitude);
  m_offset->setValue(m.offset);
  m_holdMin->setValue(m.holdMin);
  m_holdMax->setValue(m.holdMax);
  m_prbsOrder->setValue(m.prbsOrder);
  m_f0->setValue(m.f0);
  m_f1->setValue(m.f1);
  m_period->setValue(m.period);
  m_steps->setValue(m.steps);
  m_positionLimit->setValue(m.positionLimit);
}

void ExperimentPage::applyPreset(const QString& name) {
  for (const app::workflow::ExperimentRun& r : app::workflow::identificationRuns()) {
    if (r.name != name) continue;
    protocol::StartExcitation ex = r.excitation;
    ex.positionLimit = static_cast<float>(m_positionLimit->value());  // the operator's limit stays
    m_applyingPreset = true;
    setExcitation(ex);
    m_applyingPreset = false;
    m_preset->setCurrentIndex(m_preset->findData(name));
    updatePreview();
  }
}

QString ExperimentPage::preset() const {
  return m_preset->currentData().toString();
}

void ExperimentPage::setDutyCap(double percent) {
  m_dutyCap->setValue(percent);
}
double ExperimentPage::dutyCap() const {
  return m_dutyCap->value();
}

bool ExperimentPage::validateSettings(QString* error) const {
  // The connected device's period (HELLO_ACK), the firmware's before one has answered.
  const float ts = static_cast<float>(app::controlPeriodS(m_link));
  const double nyquistHz = 0.5 / ts;
  const auto fail = [error](const QString& message) {
    if (error) *error = message;
    return false;
  };
  const protocol::StartExcitation m = excitation();
  const auto kind = m.kind;
  const double cap = m_dutyCap->value();
  if (!(m.amplitude > 0))
    return fail(tr("Amplitude: must be above 0 % (a zero excitation identifies nothing)"));
  if (m.amplitude > cap)
    return fail(tr("Amplitude: %1 % exceeds the duty cap of %2 % (Safety limits)")
                    .arg(m.amplitude)
                    .arg(cap));
  if (std::fabs(m.offset) + m.amplitude > cap)
    return fail(tr("Offset: |offset| + amplitude = %1 % exceeds the duty cap of %2 %")
                    .arg(std::fabs(m.offset) + m.amplitude)
                    .arg(cap));
  if (kind == protocol::ExcitationKind::kRandomPwm) {
    if (m.minAmplitude > m.amplitude)
      return fail(tr("Min amplitude: %1 % is above the amplitude %2 %")
                      .arg(m.minAmplitude)
                      .arg(m.amplitude));
    if (m.holdMin > m.holdMax)
      return fail(tr("Hold min: %1 samples is longer than Hold max (%2 samples)")
                      .arg(m.holdMin)
                      .arg(m.holdMax));
  }
  if (kind == protocol::ExcitationKind::kChirp) {
    if (!(m.f1 > 0)) return fail(tr("f1: the chirp's end frequency must be above 0 Hz"));
    if (m.f0 >= nyquistHz || m.f1 >= nyquistHz)
      return fail(
          tr("Chirp f0: f0 and f1 must stay below the Nyquist frequency (%1 Hz)").arg(nyquistHz));
  }
  if (kind == protocol::ExcitationKind::kMultisine) {
    if (!(m.period > 4 * ts))
      return fail(tr("Period: the multisine period must exceed 4 samples (%1 s)").arg(4 * ts));
    if (m.f1 < 1.0f / m.period || m.f1 >= nyquistHz)
      return fail(tr("f1: the highest harmonic must be within 1/period (%1 Hz) and %2 Hz")
                      .arg(1.0 / m.period, 0, 'g', 3)
                      .arg(nyquistHz));
    if (m.f1 * m.period > 200)
      return fail(tr("f1: f1 × period = %1 harmonics; at most 200").arg(m.f1 * m.period));
  }
  // The device's own checks, so nothing it would refuse is ever sent.
  if (const protocol::Error e = protocol::validate(m); e != protocol::Error::kOk)
    return fail(tr("Excitation: the device would refuse it (%1)")
                    .arg(QString::fromLatin1(protocol::errorName(e))));
  if (const Status s = signal::validate(protocol::excitationSpecFrom(m, ts)); !s.ok())
    return fail(tr("Excitation: %1").arg(QString::fromLatin1(s.message)));
  return true;
}

void ExperimentPage::updateFieldStates() {
  // A field the chosen kind does not use is not shown (the form stays short).
  using K = protocol::ExcitationKind;
  const auto k = static_cast<K>(m_kind->currentData().toInt());
  const auto show = [this](QWidget* field, bool used) {
    m_form->setRowVisible(field, used);
    field->setEnabled(used);
  };
  show(m_minAmplitude, k == K::kRandomPwm);
  const bool staircase = k == K::kSteps || k == K::kAlternatingSteps;
  show(m_holdMin, k == K::kRandomPwm || k == K::kPrbs || staircase);
  show(m_holdMax, k == K::kRandomPwm);
  show(m_prbsOrder, k == K::kPrbs);
  show(m_f0, k == K::kChirp);
  show(m_f1, k == K::kChirp || k == K::kMultisine);
  show(m_period, k == K::kMultisine);
  show(m_steps, staircase);
  show(m_seed, k == K::kRandomPwm || k == K::kPrbs);  // PRBS: the register's start
}

void ExperimentPage::updatePreview() {
  if (m_applyingPreset) return;  // once, when the preset's fields are all in
  // A field edited by hand is no longer the preset's run.
  if (m_preset->currentIndex() > 0 && !presetMatches()) m_preset->setCurrentIndex(0);
  // The connected device's period (HELLO_ACK), the firmware's before one has answered.
  const float ts = static_cast<float>(app::controlPeriodS(m_link));
  m_preview.clear();
  QString error;
  updateButtons();  // Run waits for valid settings and says why
  if (!validateSettings(&error)) {
    m_previewLabel->setText(tr("Preview unavailable — %1").arg(error));
    m_previewPlot->graph(0)->data()->clear();
    m_previewPlot->replot();
    return;
  }
  signal::Excitation<float> gen;
  if (const Status s = gen.reset(protocol::excitationSpecFrom(excitation(), ts)); !s.ok()) {
    m_previewLabel->setText(tr("Preview unavailable — %1").arg(QString::fromLatin1(s.message)));
    return;
  }
  m_preview.reserve(static_cast<std::size_t>(gen.totalSamples()));
  QVector<double> t, u;
  t.reserve(gen.totalSamples());
  u.reserve(gen.totalSamples());
  float lo = 0, hi = 0;
  while (!gen.finished()) {
    const double time = gen.index() * static_cast<double>(ts);
    const float v = gen.next();
    m_preview.push_back(v);
    t.append(time);
    u.append(v);
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  m_previewLabel->setText(tr("Preview: %1 samples over %2 s, duty %3 … %4 %")
                              .arg(m_preview.size())
                              .arg(m_duration->value())
                              .arg(static_cast<double>(lo), 0, 'f', 1)
                              .arg(static_cast<double>(hi), 0, 'f', 1));
  m_previewPlot->graph(0)->setData(t, u, true);
  m_previewPlot->xAxis->setRange(0, std::max(m_duration->value(), 0.1));
  const double pad = std::max(1.0, 0.05 * (hi - lo));
  m_previewPlot->yAxis->setRange(lo - pad, hi + pad);
  m_previewPlot->replot();
}

bool ExperimentPage::isRunning() const {
  return m_run && m_run->isRunning();
}

bool ExperimentPage::startExperiment(QString* error) {
  const auto fail = [&](const QString& message) {
    setStatus(message, true);
    if (error) *error = message;
    return false;
  };
  if (isRunning()) return fail(tr("An experiment is already running: abort it first."));
  QString why;
  if (!validateSettings(&why)) return fail(tr("Refused: %1").arg(why));
  app::DeviceLink* link = m_links.link();
  if (link == nullptr || link->state() != app::DeviceLink::State::Connected)
    return fail(tr("No device connected: connect on the Connect page first."));
  if (link->deviceLatch() != protocol::FaultCode::kNone)
    return fail(tr("Not started: %1.").arg(latchedReason(link->deviceLatch())));
  if (!m_workspace.ensureSession(why)) return fail(tr("No session to record into: %1").arg(why));

  const protocol::StartExcitation ex = excitation();
  const KindInfo& info = kKinds[static_cast<std::size_t>(ex.kind)];
  const QString stem = preset().isEmpty() ? QString::fromLatin1(info.stem) : preset();
  const QString path = m_workspace.newPath(QStringLiteral("experiment"), stem, "csv");
  if (path.isEmpty()) return fail(tr("Cannot create a recording in the session folder."));

  if (m_run) m_run->deleteLater();
  m_run = new app::RunRecorder(link, this);
  connect(m_run, &app::RunRecorder::sampleRecorded, this, &ExperimentPage::onSample);
  connect(m_run, &app::RunRecorder::progress, this, [this](double f) { m_eta->update(f); });
  connect(m_run, &app::RunRecorder::finished, this, &ExperimentPage::onFinished);
  const QList<QPair<QString, QString>> meta = {
      {QStringLiteral("plant"), link->description()},
      {QStringLiteral("excitation"), QString::fromLatin1(info.stem)},
      {QStringLiteral("amplitude"), QString::number(ex.amplitude)},
      {QStringLiteral("min_amplitude"), QString::number(ex.minAmplitude)},
      {QStringLiteral("hold_samples"), QStringLiteral("%1..%2").arg(ex.holdMin).arg(ex.holdMax)},
      {QStringLiteral("duration"), QString::number(ex.duration)},
  };
  m_runSummary = tr("%1, %2 s, amplitude %3 %, seed %4")
                     .arg(tr(info.label))
                     .arg(ex.duration)
                     .arg(ex.amplitude)
                     .arg(ex.seed);
  m_haveFirstSample = false;
  m_stallShown = false;
  m_lostDuringRun = false;
  for (ScopeWidget* s : {m_dutyScope, m_positionScope, m_speedScope}) {
    s->clear();
    s->setTimeWindow(std::max(1.0, static_cast<double>(ex.duration)));
    s->setFollow(true);
  }
  m_eta->start();
  m_lastPath = path;
  if (!m_run->startExperiment(ex, path, meta, why)) {
    // RunRecorder reports a start failure both ways; finished() already cleaned up.
    return fail(tr("Could not start: %1").arg(why));
  }
  m_sinceSample.start();
  setStatus(tr("Running: %1 → %2").arg(m_runSummary, m_workspace.relative(path)), false);
  m_workspace.log(tr("Experiment started: %1, recording to %2")
                      .arg(m_runSummary, m_workspace.relative(path)));
  updateButtons();
  return true;
}

void ExperimentPage::abort() {
  if (isRunning()) m_run->abort();
}

void ExperimentPage::onSample(const protocol::Telemetry& t) {
  // The connected device's period (HELLO_ACK), the firmware's before one has answered.
  const float ts = static_cast<float>(app::controlPeriodS(m_link));
  if (!m_haveFirstSample) {
    m_haveFirstSample = true;
    m_firstSample = t.sampleIndex;
  }
  const double time = static_cast<double>(t.sampleIndex - m_firstSample) * ts;
  m_dutyScope->append(0, time, t.u);
  m_positionScope->append(0, time, t.measuredPosition);
  m_speedScope->append(0, time, t.measuredSpeed);
  m_sinceSample.start();
  if (m_stallShown) {
    m_stallShown = false;
    setStatus(tr("Running: telemetry is back."), false);
  }
}

void ExperimentPage::onFinished(const app::RunOutcome& o) {
  // The connected device's period (HELLO_ACK), the firmware's before one has answered.
  const float ts = static_cast<float>(app::controlPeriodS(m_link));
  const QString rel = QDir(m_workspace.session().root()).relativeFilePath(o.path);
  const double seconds = static_cast<double>(o.rows) * ts;
  QString registerError;
  bool registered = false;
  if (o.rows > 0) {
    QString summary = m_runSummary;
    if (o.status != app::RunOutcome::Status::kCompleted)
      summary += tr(" (ended early: %1 after %2 rows)").arg(o.message).arg(o.rows);
    registered = m_workspace.addFile(QStringLiteral("experiment"), o.path, summary, registerError);
  } else {
    QFile::remove(o.path);  // a header without data would only confuse the Identify page
  }
  QString text;
  bool warning = true;
  switch (o.status) {
    case app::RunOutcome::Status::kCompleted:
      text = tr("Done: %1 rows (%2 s) saved to %3.").arg(o.rows).arg(seconds).arg(rel);
      warning = false;
      break;
    case app::RunOutcome::Status::kAborted:
      text = tr("Aborted after %1 s; the motor was told to stop. %2 rows kept in %3.")
                 .arg(seconds)
                 .arg(o.rows)
                 .arg(rel);
      break;
    case app::RunOutcome::Status::kFailed:
      if (o.message == QLatin1String("link lost")) {
        m_lostDuringRun = true;
        text = tr("LINK LOST after %1 s of the run: the run has ended and %2 rows are kept in "
                  "%3. The device stops the motor by itself after 300 ms without heartbeats; check "
                  "the cable before running again.")
                   .arg(seconds)
                   .arg(o.rows)
                   .arg(rel);
      } else {
        text = tr("Run failed: %1. %2 rows kept%3.")
                   .arg(o.message)
                   .arg(o.rows)
                   .arg(o.rows > 0 ? tr(" in %1").arg(rel) : QString());
      }
      break;
  }
  if (o.rows > 0 && !registered)
    text += tr(" The recording could not be added to the session: %1").arg(registerError);
  if (o.status == app::RunOutcome::Status::kCompleted) {
    const int count = static_cast<int>(m_workspace.experiments().size());
    text += count >= 2 ? tr(" Next: fit the model on the Identify page.")
                       : tr(" Next: one more run (another seed) to validate the model on.");
  }
  m_eta->finish(o.status == app::RunOutcome::Status::kCompleted ? tr("done")
                : o.status == app::RunOutcome::Status::kAborted ? tr("aborted")
                                                                : tr("ended early"),
                o.status == app::RunOutcome::Status::kCompleted);
  setStatus(text, warning);
  m_workspace.log(o.status == app::RunOutcome::Status::kCompleted ? LogLevel::kInfo
                  : o.status == app::RunOutcome::Status::kAborted ? LogLevel::kWarning
                                                                  : LogLevel::kFault,
                  tr("Experiment: %1").arg(text));
  updateButtons();
  onWatchdog();
  emit experimentFinished(o);
}

void ExperimentPage::onLinkChanged(app::DeviceLink* link) {
  m_link = link;
  m_haveTelemetry = false;
  if (link != nullptr) {
    connect(link, &app::DeviceLink::stateChanged, this, &ExperimentPage::onLinkState);
    connect(link, &app::DeviceLink::latchChanged, this, &ExperimentPage::updateButtons);
    connect(link, &app::DeviceLink::telemetryReceived, this, [this](const protocol::Telemetry& t) {
      m_lastTelemetry = t;
      m_haveTelemetry = true;
    });
  }
  updateButtons();
  onWatchdog();
}

void ExperimentPage::onLinkState(app::DeviceLink::State state) {
  if (state == app::DeviceLink::State::Connected && m_lostDuringRun && m_link) {
    // The device stopped itself on the loss; say it again now that it can hear us.
    m_link->send(protocol::SetMode{});
    m_lostDuringRun = false;
    setStatus(m_status->text() + tr(" The link is back; the motor was told to stay idle."), true);
  }
  if (state != app::DeviceLink::State::Connected) m_haveTelemetry = false;
  updateButtons();
  onWatchdog();
}

void ExperimentPage::onWatchdog() {
  if (isRunning() && m_link && !m_stallShown) {
    const qint64 stallMs = std::max(50, m_link->timeoutMs() / 4);
    if (m_sinceSample.elapsed() > stallMs) {
      m_stallShown = true;
      setStatus(tr("No telemetry for %1 ms: the link may be lost. The run ends if nothing "
                   "arrives for %2 ms.")
                    .arg(m_sinceSample.elapsed())
                    .arg(m_link->timeoutMs()),
                true);
    }
  }
  QString motor;
  if (!m_link || m_link->state() == app::DeviceLink::State::Disconnected) {
    motor = tr("Motor: no device connected.");
  } else if (m_link->state() == app::DeviceLink::State::Lost) {
    motor = tr("Motor: unknown, link lost. The device stops the motor after 300 ms without heartbeats.");
  } else if (!m_haveTelemetry) {
    motor = tr("Motor: waiting for telemetry.");
  } else if (m_lastTelemetry.mode == protocol::Mode::kIdle) {
    motor = tr("Motor: stopped (device idle, duty %1 %).")
                .arg(static_cast<double>(m_lastTelemetry.u), 0, 'f', 1);
  } else {
    motor = tr("Motor: running (%1, duty %2 %).")
                .arg(modeName(m_lastTelemetry.mode))
                .arg(static_cast<double>(m_lastTelemetry.u), 0, 'f', 1);
  }
  m_motor->setText(motor);
}

void ExperimentPage::updateButtons() {
  const bool connected = m_link && m_link->state() == app::DeviceLink::State::Connected;
  const bool running = isRunning();
  QString invalid;
  validateSettings(&invalid);
  enableFor(m_runButton, !connected ? tr("no device connected (Connect page)")
                         : running  ? tr("an experiment is running")
                         : m_link->deviceLatch() != protocol::FaultCode::kNone
                             ? latchedReason(m_link->deviceLatch())
                         : !invalid.isEmpty() ? invalid
                                              : QString());
  enableFor(m_abortButton, running ? QString() : tr("no experiment is running"));
  for (QWidget* w : std::initializer_list<QWidget*>{m_kind, m_amplitude, m_offset, m_duration,
                                                    m_dutyCap, m_positionLimit})
    w->setEnabled(!running);
  if (running) {
    for (QWidget* w :
         std::initializer_list<QWidget*>{m_minAmplitude, m_holdMin, m_holdMax, m_prbsOrder, m_f0,
                                         m_f1, m_period, m_steps, m_seed})
      w->setEnabled(false);
  } else {
    updateFieldStates();
  }
}

void ExperimentPage::setStatus(const QString& text, bool warning) {
  m_status->setText(text);
  QPalette pal = palette();
  if (warning) pal.setColor(QPalette::WindowText, QColor(213, 94, 0));  // vermillion
  m_status->setPalette(pal);
}

QString ExperimentPage::statusText() const {
  return m_status->text();
}
QString ExperimentPage::motorText() const {
  return m_motor->text();
}

}  // namespace motorlab::ui
