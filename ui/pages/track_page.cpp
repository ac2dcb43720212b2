#include "ui/pages/track_page.hpp"

#include <QCheckBox>
#include <QDir>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGridLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineEdit>
#include <QProgressBar>
#include <QPushButton>
#include <QSettings>
#include <QVBoxLayout>
#include <cmath>

#include "app/files/file_refusal.hpp"
#include "app/link/control_period.hpp"
#include "app/workflow/design_preview.hpp"
#include "app/workflow/recordings.hpp"
#include "app/workflow/workflow.hpp"
#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"
#include "core/protocol/estimator_names.hpp"
#include "app/workflow/estimator_fits.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/protocol_text.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/scope/telemetry_scopes.hpp"
#include "ui/widget_state.hpp"
#include "ui/workflow/progress_eta.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

namespace {

QDoubleSpinBox* makeSpin(const char* name, double lo, double hi, double value, int decimals,
                         const QString& suffix, const QString& tip) {
  auto* s = new QDoubleSpinBox;
  s->setObjectName(QString::fromLatin1(name));
  s->setRange(lo, hi);
  s->setDecimals(decimals);
  s->setValue(value);
  s->setSuffix(suffix);
  s->setToolTip(tip);
  return s;
}

QString number(const QJsonObject& m, const char* key, int decimals) {
  return QString::number(m[QLatin1String(key)].toDouble(), 'f', decimals);
}

}  // namespace

TrackPage::TrackPage(LinkManager& links, Workspace& workspace, QWidget* parent)
    : QWidget(parent), m_links(links), m_workspace(workspace) {
  qRegisterMetaType<motorlab::app::RunOutcome>();
  buildUi();
  prefillFromModel();
  connect(&links, &LinkManager::linkChanged, this, &TrackPage::onLinkChanged);
  connect(&workspace, &Workspace::controllerChanged, this, [this] {
    if (m_workspace.hasController() && !isRunning()) {
      m_preview->setChecked(
          (m_workspace.controller().flags & protocol::SetMpc::kFlagReferencePreview) != 0);
      const protocol::SetEstimator& e = m_workspace.estimator();
      setEstimator(e.kind);
      if (e.kind == protocol::EstimatorKind::kFriction || e.kind == protocol::EstimatorKind::kCurrent)
        setFriction(e.deadBand, e.frictionPositive, e.frictionNegative);
      if (e.kind == protocol::EstimatorKind::kCurrent)
        setArmature(e.resistance, e.inductance, e.backEmf);
    }
    updateControls();
  });
  connect(&workspace, &Workspace::modelChanged, this, [this] {
    if (!isRunning()) prefillFromModel();
    updateControls();
  });
  connect(&workspace, &Workspace::sessionChanged, this, &TrackPage::showLastRun);
  onLinkChanged(links.link());
}

TrackPage::~TrackPage() {
  if (isRunning()) m_run->abort();  // the motor never runs on without its page
}

void TrackPage::buildUi() {
  auto* root = new QHBoxLayout(this);
  auto* left = new QVBoxLayout;
  root->addLayout(left, 0);

  auto* refBox = new QGroupBox(tr("Reference and estimator"), this);
  auto* form = new QFormLayout(refBox);
  m_kind = new QComboBox;
  m_kind->setObjectName(QStringLiteral("referenceCombo"));
  m_kind->addItem(tr("Step"), static_cast<int>(Reference::kStep));
  m_kind->addItem(tr("Sine"), static_cast<int>(Reference::kSine));
  m_kind->addItem(tr("Square"), static_cast<int>(Reference::kSquare));
  m_kind->addItem(tr("Ramp"), static_cast<int>(Reference::kRamp));
  m_kind->addItem(tr("Custom CSV (streamed)"), static_cast<int>(Reference::kCsv));
  m_kind->setToolTip(tr("The position reference, generated on the device or streamed from a CSV."));
  m_amplitude = makeSpin("trackAmplitudeSpin", -100, 100, 2.0, 2, tr(" m"),
                         tr("Step height or sine/square amplitude [m]."));
  m_period = makeSpin("trackPeriodSpin", 0.1, 1000, 10.0, 2, tr(" s"), tr("Sine/square period [s]."));
  m_slope = makeSpin("trackSlopeSpin", -20, 20, 0.5, 2, tr(" m/s"), tr("Ramp slope [m/s]."));
  m_csvPath = new QLineEdit;
  m_csvPath->setObjectName(QStringLiteral("csvPathEdit"));
  m_csvPath->setToolTip(
      tr("CSV with a column-name row: positions [m] every control period, or "
         "time [s] and position [m]."));
  m_csvBrowse = new QPushButton(tr("Browse…"));
  m_csvBrowse->setObjectName(QStringLiteral("csvBrowseButton"));
  auto* csvRow = new QHBoxLayout;
  csvRow->addWidget(m_csvPath, 1);
  csvRow->addWidget(m_csvBrowse);
  m_preview = new QCheckBox(tr("Reference preview"));
  m_preview->setObjectName(QStringLiteral("trackPreviewCheck"));
  m_preview->setToolTip(
      tr("The MPC sees the future reference r(k+1..k+Np) (sets the SET_MPC flag for this run)."));
  m_duration = makeSpin("trackDurationSpin", 0.1, 3600, 15.0, 1, tr(" s"),
                        tr("Closed-loop time to run and record [s]."));
  form->addRow(tr("Kind"), m_kind);
  form->addRow(tr("Amplitude"), m_amplitude);
  form->addRow(tr("Period"), m_period);
  form->addRow(tr("Slope"), m_slope);
  form->addRow(tr("CSV"), csvRow);
  form->addRow(m_preview);
  form->addRow(tr("Duration"), m_duration);
  m_estimator = new QComboBox;
  m_estimator->setObjectName(QStringLiteral("trackEstimatorCombo"));
  for (const protocol::EstimatorName& e : protocol::kEstimatorNames) {
    m_estimator->addItem(QString::fromLatin1(e.name), static_cast<int>(e.kind));
    m_estimator->setItemData(m_estimator->count() - 1, tr(e.description), Qt::ToolTipRole);
  }
  m_estimator->setToolTip(
      tr("The state estimate the MPC runs on for this run (SET_ESTIMATOR); the "
         "position scope plots it against the encoder. The Control page's "
         "choice by default."));
  m_deadBand =
      makeSpin("trackDeadBandSpin", 0, 100, 0, 2, tr(" %"),
               tr("Friction estimator: the driver's dead band [duty %] (friction-aware fit)."));
  m_frictionPositive =
      makeSpin("trackFrictionPositiveSpin", -100, 100, 0, 2, tr(" %"),
               tr("Friction estimator: duty lost to friction moving forward [%]."));
  m_frictionNegative = makeSpin("trackFrictionNegativeSpin", -100, 100, 0, 2, tr(" %"),
                                tr("Friction estimator: duty lost to friction moving backward [%] "
                                   "(at most the forward level)."));
  m_resistance = makeSpin("trackResistanceSpin", 0, 100, 0, 3, tr(" Ω"),
                          tr("Current estimator: the armature's resistance R [Ω] (identified)."));
  m_inductance = makeSpin("trackInductanceSpin", 0, 1000, 0, 2, tr(" mH"),
                          tr("Current estimator: the armature's inductance L [mH] (identified)."));
  m_backEmf = makeSpin("trackBackEmfSpin", 0, 100, 0, 3, tr(" V·s/m"),
                       tr("Current estimator: the back-EMF constant Ke in volts per m/s of the "
                          "wheel (identified)."));
  // One row for each three (the page's column stays short enough for 1280 x 800).
  auto* frictionRow = new QHBoxLayout;
  for (QDoubleSpinBox* spin : {m_deadBand, m_frictionPositive, m_frictionNegative})
    frictionRow->addWidget(spin, 1);
  auto* armatureRow = new QHBoxLayout;
  for (QDoubleSpinBox* spin : {m_resistance, m_inductance, m_backEmf})
    armatureRow->addWidget(spin, 1);
  form->addRow(tr("Estimator"), m_estimator);
  form->addRow(tr("Dead band, ±"), frictionRow);
  form->addRow(tr("R, L, Ke"), armatureRow);
  left->addWidget(refBox);

  auto* buttons = new QHBoxLayout;
  m_start = new QPushButton(tr("&Start"));
  m_start->setObjectName(QStringLiteral("startButton"));
  m_start->setToolTip(
      tr("Load model, controller and reference on the device and run closed loop."));
  m_stop = new QPushButton(tr("S&top"));
  m_stop->setObjectName(QStringLiteral("stopButton"));
  m_stop->setToolTip(tr("Idle the motor (duty 0) and end the run; the rows so far are kept."));
  buttons->addWidget(m_start);
  buttons->addWidget(m_stop);
  left->addLayout(buttons);
  m_progress = new QProgressBar;
  m_progress->setObjectName(QStringLiteral("trackProgress"));
  m_progress->setRange(0, 1000);
  m_progress->setValue(0);
  m_progress->setFormat(QStringLiteral("%p %"));
  m_progress->setToolTip(tr("Closed-loop time recorded, of the duration, and the time left."));
  m_eta = std::make_unique<ProgressEta>(m_progress);
  left->addWidget(m_progress);
  m_status = new QLabel;
  m_status->setObjectName(QStringLiteral("trackStatus"));
  m_status->setWordWrap(true);
  m_status->setTextInteractionFlags(Qt::TextSelectableByMouse);
  left->addWidget(m_status);
  m_metricsLabel = new QLabel;
  m_metricsLabel->setObjectName(QStringLiteral("metricsLabel"));
  m_metricsLabel->setWordWrap(true);
  m_metricsLabel->setTextInteractionFlags(Qt::TextSelectableByMouse);
  m_metricsLabel->setToolTip(tr("Scored against the encoder (the truth), not the estimate."));
  left->addWidget(m_metricsLabel);
  left->addStretch(1);

  auto* grid = new QGridLayout;
  root->addLayout(grid, 1);
  m_scopes = std::make_unique<TelemetryScopes>(this, QStringLiteral("track"));
  m_scopes->setEstimateName(tr("sensorless estimate"));
  m_scopes->setTimeWindow(m_duration->value());
  grid->addWidget(m_scopes->position(), 0, 0, 1, 2);
  grid->addWidget(m_scopes->speed(), 1, 0);
  grid->addWidget(m_scopes->duty(), 1, 1);
  grid->addWidget(m_scopes->solver(), 2, 0, 1, 2);
  grid->setRowStretch(0, 2);
  grid->setRowStretch(1, 1);
  grid->setRowStretch(2, 1);

  connect(m_kind, &QComboBox::currentIndexChanged, this, &TrackPage::updateControls);
  connect(m_estimator, &QComboBox::currentIndexChanged, this, &TrackPage::updateControls);
  connect(m_csvPath, &QLineEdit::textChanged, this, &TrackPage::updateControls);
  connect(m_start, &QPushButton::clicked, this, [this] { startTracking(); });
  connect(m_stop, &QPushButton::clicked, this, &TrackPage::stop);
  connect(m_csvBrowse, &QPushButton::clicked, this, [this] {
    const QString path = QFileDialog::getOpenFileName(this, tr("Reference CSV"), m_csvPath->text(),
                                                      tr("CSV files (*.csv);;All files (*)"));
    if (!path.isEmpty()) m_csvPath->setText(path);
  });
}

void TrackPage::setReference(Reference kind) {
  m_kind->setCurrentIndex(m_kind->findData(static_cast<int>(kind)));
}
TrackPage::Reference TrackPage::reference() const {
  return static_cast<Reference>(m_kind->currentData().toInt());
}
void TrackPage::setAmplitude(double metres) {
  m_amplitude->setValue(metres);
}
void TrackPage::setPeriod(double seconds) {
  m_period->setValue(seconds);
}
void TrackPage::setDuration(double seconds) {
  m_duration->setValue(seconds);
}
void TrackPage::setCsvPath(const QString& path) {
  m_csvPath->setText(path);
}
void TrackPage::setReferencePreview(bool on) {
  m_preview->setChecked(on);
}

void TrackPage::setEstimator(protocol::EstimatorKind kind) {
  m_estimator->setCurrentIndex(std::max(0, m_estimator->findData(static_cast<int>(kind))));
}
protocol::EstimatorKind TrackPage::estimator() const {
  return static_cast<protocol::EstimatorKind>(m_estimator->currentData().toInt());
}
void TrackPage::setFriction(double deadBand, double levelPositive, double levelNegative) {
  m_deadBand->setValue(deadBand);
  m_frictionPositive->setValue(levelPositive);
  m_frictionNegative->setValue(levelNegative);
}

void TrackPage::setArmature(double resistance, double inductance, double backEmf) {
  m_resistance->setValue(resistance);
  m_inductance->setValue(inductance * 1e3);
  m_backEmf->setValue(backEmf);
}

void TrackPage::prefillFromModel() {
  const ident::ModelFile* m = m_workspace.model();
  if (m == nullptr) return;
  if (m->friction) {
    const auto& f = m->friction->friction;
    setFriction(f.deadBand, f.levelPositive, f.levelNegative);
  }
  if (m->armature)
    setArmature(m->armature->resistance, m->armature->inductance, m->armature->back_emf);
}

void TrackPage::saveSettings(QSettings& settings) const {
  settings.setValue(QStringLiteral("track/reference"), referenceName());
  settings.setValue(QStringLiteral("track/amplitude"), m_amplitude->value());
  settings.setValue(QStringLiteral("track/period"), m_period->value());
  settings.setValue(QStringLiteral("track/slope"), m_slope->value());
  settings.setValue(QStringLiteral("track/csv"), m_csvPath->text());
  settings.setValue(QStringLiteral("track/preview"), m_preview->isChecked());
  settings.setValue(QStringLiteral("track/duration"), m_duration->value());
  settings.setValue(QStringLiteral("track/estimator"), m_estimator->currentText());
  settings.setValue(QStringLiteral("track/deadBand"), m_deadBand->value());
  settings.setValue(QStringLiteral("track/frictionPositive"), m_frictionPositive->value());
  settings.setValue(QStringLiteral("track/frictionNegative"), m_frictionNegative->value());
  settings.setValue(QStringLiteral("track/resistance"), m_resistance->value());
  settings.setValue(QStringLiteral("track/inductanceMh"), m_inductance->value());
  settings.setValue(QStringLiteral("track/backEmf"), m_backEmf->value());
}

void TrackPage::restoreSettings(const QSettings& settings) {
  const QString kind =
      settings.value(QStringLiteral("track/reference"), QStringLiteral("step")).toString();
  for (Reference r : {Reference::kStep, Reference::kSine, Reference::kSquare, Reference::kRamp,
                      Reference::kCsv}) {
    setReference(r);
    if (referenceName() == kind) break;
  }
  if (referenceName() != kind) setReference(Reference::kStep);
  m_amplitude->setValue(settings.value(QStringLiteral("track/amplitude"), 2.0).toDouble());
  m_period->setValue(settings.value(QStringLiteral("track/period"), 10.0).toDouble());
  m_slope->setValue(settings.value(QStringLiteral("track/slope"), 0.5).toDouble());
  m_csvPath->setText(settings.value(QStringLiteral("track/csv")).toString());
  m_preview->setChecked(settings.value(QStringLiteral("track/preview"), false).toBool());
  m_duration->setValue(settings.value(QStringLiteral("track/duration"), 15.0).toDouble());
  protocol::EstimatorKind estimatorKind = protocol::EstimatorKind::kSensorless;
  protocol::estimatorFromName(
      settings.value(QStringLiteral("track/estimator")).toString().toStdString(), estimatorKind);
  setEstimator(estimatorKind);
  setFriction(settings.value(QStringLiteral("track/deadBand"), 0.0).toDouble(),
              settings.value(QStringLiteral("track/frictionPositive"), 0.0).toDouble(),
              settings.value(QStringLiteral("track/frictionNegative"), 0.0).toDouble());
  setArmature(settings.value(QStringLiteral("track/resistance"), 0.0).toDouble(),
              settings.value(QStringLiteral("track/inductanceMh"), 0.0).toDouble() * 1e-3,
              settings.value(QStringLiteral("track/backEmf"), 0.0).toDouble());
  updateControls();
}

bool TrackPage::isRunning() const {
  return m_run != nullptr && m_run->isRunning();
}

const std::vector<protocol::Telemetry>& TrackPage::samples() const {
  static const std::vector<protocol::Telemetry> none;
  return m_run != nullptr ? m_run->samples() : none;
}

protocol::SetReference TrackPage::referenceMessage() const {
  protocol::SetReference r;
  r.amplitude = static_cast<float>(m_amplitude->value());
  r.period = static_cast<float>(m_period->value());
  r.slope = static_cast<float>(m_slope->value());
  switch (reference()) {
    case Reference::kSine:
      r.kind = protocol::ReferenceKind::kSine;
      break;
    case Reference::kSquare:
      r.kind = protocol::ReferenceKind::kSquare;
      break;
    case Reference::kRamp:
      r.kind = protocol::ReferenceKind::kRamp;
      break;
    case Reference::kCsv:
      r.kind = protocol::ReferenceKind::kStreamed;
      // The metrics score a custom reference from its start: one period to skip.
      r.period = static_cast<float>(app::controlPeriodS(m_link));
      break;
    default:
      r.kind = protocol::ReferenceKind::kStep;
      break;
  }
  return r;
}

QString TrackPage::referenceName() const {
  switch (reference()) {
    case Reference::kSine:
      return QStringLiteral("sine");
    case Reference::kSquare:
      return QStringLiteral("square");
    case Reference::kRamp:
      return QStringLiteral("ramp");
    case Reference::kCsv:
      return QStringLiteral("csv");
    default:
      return QStringLiteral("step");
  }
}

bool TrackPage::readReferenceCsv(const QString& path, double ts, std::vector<float>& out,
                                 QString& error) {
  // The one CSV reader (core/ident's table layer): header block, column names, numbers.
  const auto table = ident::readCsvTable(path.toStdString());
  if (!table.ok()) {
    error = app::fileRefusal(path, table.error().message);
    return false;
  }
  const std::size_t columns = table->columns.size();
  if (columns > 2) {
    error = QStringLiteral("%1: expected 1 column (position) or 2 (time, position), found %2")
                .arg(path)
                .arg(columns);
    return false;
  }
  const std::vector<double>& value = table->values.back();
  const std::vector<double> time = columns == 2 ? table->values.front() : std::vector<double>{};
  for (std::size_t k = 1; k < time.size(); ++k) {
    if (!(time[k] > time[k - 1])) {
      error = QStringLiteral("%1: line %2: time %3 s does not increase")
                  .arg(path)
                  .arg(table->rowLines[k])
                  .arg(time[k]);
      return false;
    }
  }
  if (value.empty()) {
    error = QStringLiteral("%1: no reference samples").arg(path);
    return false;
  }
  out.clear();
  // One hour at the control period, the longest run the page offers.
  const auto maxSamples = static_cast<std::size_t>(std::lround(3600.0 / ts)) + 1;
  const double span = columns == 2 ? time.back() - time.front() : static_cast<double>(value.size()) * ts;
  if (span / ts + 1 > static_cast<double>(maxSamples)) {
    error = QStringLiteral("%1: the reference spans %2 s, more than the 3600 s a run may last")
                .arg(path)
                .arg(span, 0, 'f', 1);
    return false;
  }
  if (columns == 1) {
    out.assign(value.begin(), value.end());
    return true;
  }
  // Resampled at the control period from the first time on, the ends held.
  std::size_t j = 0;
  const auto n = static_cast<std::size_t>(std::floor(span / ts + 1e-9)) + 1;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = time.front() + static_cast<double>(i) * ts;
    while (j + 1 < time.size() && time[j + 1] <= t) ++j;
    if (j + 1 >= time.size()) {
      out.push_back(static_cast<float>(value.back()));
      continue;
    }
    const double a = (t - time[j]) / (time[j + 1] - time[j]);
    out.push_back(static_cast<float>(value[j] + a * (value[j + 1] - value[j])));
  }
  return true;
}

bool TrackPage::startTracking(QString* errorOut) {
  const auto fail = [&](const QString& e) {
    setStatus(tr("Not started: %1.").arg(e), true);
    if (errorOut) *errorOut = e;
    return false;
  };
  if (isRunning()) return fail(tr("a run is in progress"));
  if (m_link == nullptr || m_link->state() != app::DeviceLink::State::Connected) {
    return fail(tr("no device connected (Connect page)"));
  }
  if (m_link->deviceLatch() != protocol::FaultCode::kNone)
    return fail(latchedReason(m_link->deviceLatch()));
  if (m_workspace.model() == nullptr) return fail(tr("no model: identify or load one first"));
  if (!m_workspace.hasController()) {
    return fail(tr("no controller: design one on the Control page and upload it"));
  }
  app::TrackPlan plan;
  const double ts = m_link->hasDeviceInfo() ? m_link->deviceInfo().controlPeriodUs * 1e-6 : 0.0;
  app::workflow::EstimatorModels models;
  if (const app::workflow::Step s =
          app::workflow::estimatorModelsOf(*m_workspace.model(), models, ts);
      !s.ok())
    return fail(tr("the model cannot be discretised: %1").arg(s.message));
  plan.model = models.linear;
  plan.mpc = m_workspace.controller();
  plan.mpc.flags &= static_cast<std::uint8_t>(~protocol::SetMpc::kFlagReferencePreview);
  if (m_preview->isChecked()) plan.mpc.flags |= protocol::SetMpc::kFlagReferencePreview;
  // The fields (prefilled from the model's fits) are what runs: friction and current take the
  // levels, current R, L and Ke. Without the model's friction-aware fit its linear part is the
  // model.
  const protocol::EstimatorKind kind = estimator();
  if (kind == protocol::EstimatorKind::kFriction || kind == protocol::EstimatorKind::kCurrent) {
    if (!models.friction) {
      ident::FrictionFit fit;
      fit.discrete = models.linear;
      models.friction = fit;
    }
    models.friction->friction.deadBand = m_deadBand->value();
    models.friction->friction.levelPositive = m_frictionPositive->value();
    models.friction->friction.levelNegative = m_frictionNegative->value();
  }
  if (kind == protocol::EstimatorKind::kCurrent) {
    if (m_resistance->value() <= 0 || m_backEmf->value() <= 0)
      return fail(tr("the current estimator needs R > 0 and Ke > 0: fit the armature on the "
                     "Identify page (Friction-aware fit and armature) or type them in"));
    ident::MotorFit motor = models.motor.value_or(ident::MotorFit{});
    motor.resistance = m_resistance->value();
    motor.inductance = m_inductance->value() * 1e-3;
    motor.back_emf = m_backEmf->value();
    motor.dead_band = m_deadBand->value();
    models.motor = motor;
  }
  if (const app::workflow::Step s = app::workflow::configureEstimator(kind, models, plan);
      !s.ok())
    return fail(s.message);
  plan.reference = referenceMessage();
  plan.duration = m_duration->value();
  if (reference() == Reference::kCsv) {
    QString error;
    if (m_csvPath->text().isEmpty()) return fail(tr("choose the reference CSV"));
    if (!readReferenceCsv(m_csvPath->text(), plan.model.ts, plan.setpoints, error))
      return fail(error);
  }
  const QString path =
      m_workspace.newPath(QStringLiteral("run"), QStringLiteral("track-%1").arg(referenceName()),
                          QStringLiteral("csv"));
  if (path.isEmpty()) return fail(tr("no session folder could be opened"));

  if (m_run != nullptr) m_run->deleteLater();
  m_run = new app::RunRecorder(m_link, this);
  connect(m_run, &app::RunRecorder::sampleRecorded, this, &TrackPage::onSample);
  connect(m_run, &app::RunRecorder::finished, this, &TrackPage::onFinished);
  connect(m_run, &app::RunRecorder::progress, this, [this](double f) { m_eta->update(f); });
  m_runReference = plan.reference;
  m_runTs = app::controlPeriodS(m_link);
  m_haveFirst = false;
  m_scopes->clear();
  m_scopes->setTimeWindow(plan.duration);
  m_metrics = {};
  m_metricsLabel->clear();
  m_eta->start();
  const QString estimator = QString::fromLatin1(protocol::estimatorName(plan.estimator.kind));
  m_scopes->setEstimateName(tr("%1 estimate").arg(estimator));
  m_lastSummary = tr("tracking, %1, %2 s, %3 estimator%4")
                      .arg(referenceName())
                      .arg(plan.duration)
                      .arg(estimator)
                      .arg(m_preview->isChecked() ? tr(", reference preview") : QString());
  QString error;
  // Enough to score the run again when the session is reopened.
  const QList<QPair<QString, QString>> meta{
      {QStringLiteral("reference"), referenceName()},
      {QStringLiteral("amplitude"), QString::number(plan.reference.amplitude)},
      {QStringLiteral("period"), QString::number(plan.reference.period)},
      {QStringLiteral("slope"), QString::number(plan.reference.slope)},
      {QStringLiteral("duration"), QString::number(plan.duration)},
      {QStringLiteral("preview"), m_preview->isChecked() ? QStringLiteral("on") : QStringLiteral("off")},
      {QStringLiteral("estimator"), estimator}};
  if (!m_run->startTracking(plan, path, meta, error)) return fail(error);
  m_lastPath = path;
  const QStringList limits = app::workflow::deviceModelLimits(*m_workspace.model());
  setStatus(tr("Running: %1 → %2").arg(m_lastSummary, QFileInfo(path).fileName()) +
                (limits.isEmpty() ? QString()
                                  : tr(". Warning: %1").arg(limits.join(QStringLiteral("; ")))),
            !limits.isEmpty());
  m_workspace.log(tr("Track: started %1, recording to %2").arg(m_lastSummary, m_workspace.relative(path)));
  updateControls();
  if (errorOut) errorOut->clear();
  return true;
}

void TrackPage::stop() {
  if (isRunning()) m_run->abort();
}

void TrackPage::onSample(const protocol::Telemetry& t) {
  if (!m_haveFirst) {
    m_haveFirst = true;
    m_firstSample = t.sampleIndex;
  }
  m_scopes->append(static_cast<double>(t.sampleIndex - m_firstSample) * m_runTs, t);
}

void TrackPage::onFinished(const app::RunOutcome& outcome) {
  QString error;
  QString summary = m_lastSummary;
  if (outcome.status != app::RunOutcome::Status::kCompleted)
    summary += tr(" — ended early: %1").arg(outcome.message);
  if (outcome.rows > 0 &&
      !m_workspace.addFile(QStringLiteral("run"), outcome.path, summary, error)) {
    setStatus(tr("The run could not be registered in the session: %1").arg(error), true);
  }
  if (!m_run->samples().empty())
    m_metrics = app::workflow::trackingMetrics(m_run->samples(), m_runReference, m_runTs);
  showMetrics(static_cast<double>(m_run->samples().size()) * m_runTs);
  const QString file = m_workspace.relative(outcome.path);
  QString text;
  switch (outcome.status) {
    case app::RunOutcome::Status::kCompleted:
      text = tr("Done: %1 rows in %2.").arg(outcome.rows).arg(QFileInfo(outcome.path).fileName());
      text += m_runReference.kind == protocol::ReferenceKind::kStep
                  ? tr(" Next: a sine (Kind: Sine), or new weights on the Control page.")
                  : tr(" Next: new weights on the Control page (Apply while a run goes on).");
      setStatus(text, false);
      break;
    case app::RunOutcome::Status::kAborted:
      text = tr("Stopped: the motor is idle; %1 rows kept in %2.")
                 .arg(outcome.rows)
                 .arg(QFileInfo(outcome.path).fileName());
      setStatus(text, false);
      break;
    case app::RunOutcome::Status::kFailed:
      text = tr("Run ended: %1. %2 rows kept in %3.")
                 .arg(outcome.message)
                 .arg(outcome.rows)
                 .arg(QFileInfo(outcome.path).fileName());
      setStatus(text, true);
      break;
  }
  m_eta->finish(outcome.status == app::RunOutcome::Status::kCompleted ? tr("done")
                : outcome.status == app::RunOutcome::Status::kAborted ? tr("stopped")
                                                                      : tr("ended early"),
                outcome.status == app::RunOutcome::Status::kCompleted);
  const QString metrics = m_metricsLabel->text().split(QLatin1Char('\n')).value(0);
  m_workspace.log(outcome.status == app::RunOutcome::Status::kCompleted ? LogLevel::kInfo
                  : outcome.status == app::RunOutcome::Status::kAborted ? LogLevel::kWarning
                                                                        : LogLevel::kFault,
                  tr("Track: %1 %2 (%3)%4")
                      .arg(m_lastSummary,
                           outcome.status == app::RunOutcome::Status::kCompleted ? tr("done")
                           : outcome.status == app::RunOutcome::Status::kAborted
                               ? tr("stopped by the operator")
                               : tr("ended: %1").arg(outcome.message),
                           tr("%1 rows in %2").arg(outcome.rows).arg(file),
                           metrics.isEmpty() ? QString() : QStringLiteral(": ") + metrics));
  updateControls();
  emit trackingFinished(outcome);
}

void TrackPage::showMetrics(double seconds) {
  QStringList lines;
  if (m_metrics.contains("final_error_m")) {
    lines << tr("Rise time %1, overshoot %2 %, settling %3, final error %4 m")
                 .arg(m_metrics["rise_time_s"].toDouble() < 0
                          ? tr("not reached")
                          : tr("%1 s").arg(number(m_metrics, "rise_time_s", 2)),
                      number(m_metrics, "overshoot_percent", 1),
                      app::workflow::settlingText(m_metrics["settling_time_s"].toDouble(), seconds),
                      number(m_metrics, "final_error_m", 3));
  } else if (m_metrics.contains("rms_error_m")) {
    lines << tr("RMS error %1 m, max error %2 m (after the first period)")
                 .arg(number(m_metrics, "rms_error_m", 3), number(m_metrics, "max_error_m", 3));
  }
  if (!m_metrics.isEmpty()) {
    lines << tr("Estimate vs encoder: RMS %1 m, drift at the end %2 m")
                 .arg(number(m_metrics, "estimate_rms_error_m", 3),
                      number(m_metrics, "estimate_drift_m", 3));
    lines << tr("QP iterations mean %1, max %2; solve time mean %3 µs, max %4 µs")
                 .arg(number(m_metrics, "qp_iterations_mean", 1),
                      number(m_metrics, "qp_iterations_max", 0),
                      number(m_metrics, "solve_time_us_mean", 0),
                      number(m_metrics, "solve_time_us_max", 0));
    for (const QString& w : app::workflow::runWarnings(m_metrics))
      lines << tr("Warning: %1").arg(w);
  }
  m_metricsLabel->setText(lines.join(QLatin1Char('\n')));
}

void TrackPage::showLastRun() {
  // A reopened session: its last run in the scopes, with its metrics, as when it ended.
  if (isRunning() || !m_workspace.hasSession()) return;
  QString last;
  for (const app::SessionEntry& e : m_workspace.session().entries())
    if (e.kind == QLatin1String("run")) last = QDir(m_workspace.session().root()).filePath(e.path);
  if (last.isEmpty() || last == m_lastPath) return;
  app::workflow::TelemetryRecording rec;
  QString error;
  if (!app::workflow::readTelemetryRecording(last, rec, error)) {
    setStatus(tr("The session's last run cannot be shown: %1").arg(error), true);
    return;
  }
  const QString kind = rec.metadata.value(QStringLiteral("reference"), QStringLiteral("step"));
  protocol::SetReference ref;
  ref.kind = kind == QLatin1String("sine")     ? protocol::ReferenceKind::kSine
             : kind == QLatin1String("square") ? protocol::ReferenceKind::kSquare
             : kind == QLatin1String("ramp")   ? protocol::ReferenceKind::kRamp
             : kind == QLatin1String("csv")    ? protocol::ReferenceKind::kStreamed
                                               : protocol::ReferenceKind::kStep;
  ref.amplitude = rec.metadata.value(QStringLiteral("amplitude"), QStringLiteral("2")).toFloat();
  ref.period = rec.metadata.value(QStringLiteral("period"), QStringLiteral("10")).toFloat();
  ref.slope = rec.metadata.value(QStringLiteral("slope"), QStringLiteral("0.5")).toFloat();
  m_lastPath = last;
  m_runTs = rec.ts;
  m_scopes->clear();
  const double seconds = static_cast<double>(rec.samples.size()) * rec.ts;
  m_scopes->setTimeWindow(std::max(1.0, seconds));
  const QString estimator = rec.metadata.value(QStringLiteral("estimator"));
  if (!estimator.isEmpty()) m_scopes->setEstimateName(tr("%1 estimate").arg(estimator));
  for (const protocol::Telemetry& t : rec.samples)
    m_scopes->append(static_cast<double>(t.sampleIndex) * rec.ts, t);
  m_metrics = app::workflow::trackingMetrics(rec.samples, ref, rec.ts);
  showMetrics(seconds);
  setStatus(tr("The session's last run: %1 (%2 rows).")
                .arg(m_workspace.relative(last))
                .arg(rec.samples.size()),
            false);
}

void TrackPage::onLinkChanged(app::DeviceLink* link) {
  m_link = link;
  if (link != nullptr) {
    connect(link, &app::DeviceLink::helloReceived, this,
            [this](const protocol::HelloAck& h) { m_scopes->setIterationCap(h.maxIterations); });
    connect(link, &app::DeviceLink::latchChanged, this, &TrackPage::updateControls);
    connect(link, &app::DeviceLink::stateChanged, this, [this](app::DeviceLink::State s) {
      // A run shows its own end; outside one the loss is still worth saying.
      const QString lost = tr("Link lost.");
      if (s == app::DeviceLink::State::Lost && !isRunning() && !m_status->text().startsWith(lost)) {
        setStatus(QStringLiteral("%1 %2").arg(lost, m_status->text()).trimmed(), true);
      }
      if (s == app::DeviceLink::State::Connected && m_status->text().startsWith(lost)) {
        setStatus(m_status->text().mid(lost.size()).trimmed(), false);
      }
      updateControls();
    });
  }
  updateControls();
}

void TrackPage::setStatus(const QString& text, bool error) {
  m_status->setText(text);
  m_status->setStyleSheet(error ? QStringLiteral("color: #d55e00;") : QString());
}

void TrackPage::updateControls() {
  const bool running = isRunning();
  const bool connected = m_link != nullptr && m_link->state() == app::DeviceLink::State::Connected;
  enableFor(m_start, running ? tr("a run is in progress")
                     : !connected ? tr("no device connected (Connect page)")
                     : m_link->deviceLatch() != protocol::FaultCode::kNone
                         ? latchedReason(m_link->deviceLatch())
                     : m_workspace.model() == nullptr ? tr("no model: identify or load one first")
                     : !m_workspace.hasController()
                         ? tr("no controller: design one on the Control page and upload it")
                     : reference() == Reference::kCsv && m_csvPath->text().isEmpty()
                         ? tr("choose the reference CSV")
                         : QString());
  enableFor(m_stop, running ? QString() : tr("no run is in progress"));
  const Reference k = reference();
  m_amplitude->setEnabled(k != Reference::kRamp && k != Reference::kCsv);
  m_period->setEnabled(k == Reference::kSine || k == Reference::kSquare);
  m_slope->setEnabled(k == Reference::kRamp);
  m_csvPath->setEnabled(k == Reference::kCsv);
  m_csvBrowse->setEnabled(k == Reference::kCsv);
  for (QWidget* w : std::initializer_list<QWidget*>{m_kind, m_preview, m_duration, m_estimator})
    w->setEnabled(!running);
  const bool current = estimator() == protocol::EstimatorKind::kCurrent;
  const bool friction = estimator() == protocol::EstimatorKind::kFriction || current;
  for (QWidget* w :
       std::initializer_list<QWidget*>{m_deadBand, m_frictionPositive, m_frictionNegative})
    w->setEnabled(!running && friction);
  for (QWidget* w : std::initializer_list<QWidget*>{m_resistance, m_inductance, m_backEmf})
    w->setEnabled(!running && current);
}

}  // namespace motorlab::ui
