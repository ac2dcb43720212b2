#include "ui/pages/track_page.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFile>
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
#include <QTextStream>
#include <QVBoxLayout>
#include <cmath>

#include "app/link/control_period.hpp"
#include "app/workflow/workflow.hpp"
#include "core/ident/model_file.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/scope/plot_palette.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/workflow/workspace.hpp"

namespace motorlab::ui {

namespace {

using namespace series;  // the plots' colours (ui/scope/plot_palette.hpp)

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
  connect(&links, &LinkManager::linkChanged, this, &TrackPage::onLinkChanged);
  connect(&workspace, &Workspace::controllerChanged, this, [this] {
    if (m_workspace.hasController() && !isRunning()) {
      m_preview->setChecked(
          (m_workspace.controller().flags & protocol::SetMpc::kFlagReferencePreview) != 0);
    }
    updateControls();
  });
  connect(&workspace, &Workspace::modelChanged, this, &TrackPage::updateControls);
  onLinkChanged(links.link());
}

TrackPage::~TrackPage() {
  if (isRunning()) m_run->abort();  // the motor never runs on without its page
}

void TrackPage::buildUi() {
  auto* root = new QHBoxLayout(this);
  auto* left = new QVBoxLayout;
  root->addLayout(left, 0);

  auto* refBox = new QGroupBox(tr("Reference"), this);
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
      tr("CSV: one column of positions [m] every control period (20 ms), or "
         "two columns time [s], position [m]."));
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
  m_progress->setTextVisible(false);
  m_progress->setToolTip(tr("Closed-loop time recorded, of the duration."));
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
  m_position = new ScopeWidget(tr("Position"), tr("position [m]"), this);
  m_position->setObjectName(QStringLiteral("trackPositionScope"));
  m_position->addChannel(tr("reference"), QStringLiteral("m"), kOrange);
  m_position->addChannel(tr("sensorless estimate"), QStringLiteral("m"), kBlue);
  m_position->addChannel(tr("encoder"), QStringLiteral("m"), kGreen);
  m_speed = new ScopeWidget(tr("Speed"), tr("speed [m/s]"), this);
  m_speed->setObjectName(QStringLiteral("trackSpeedScope"));
  m_speed->addChannel(tr("estimate"), QStringLiteral("m/s"), kBlue);
  m_speed->addChannel(tr("encoder"), QStringLiteral("m/s"), kGreen);
  m_duty = new ScopeWidget(tr("Duty"), tr("duty [%]"), this);
  m_duty->setObjectName(QStringLiteral("trackDutyScope"));
  m_duty->addChannel(tr("u"), QStringLiteral("%"), kVermillion);
  m_solver = new ScopeWidget(tr("QP solver"), tr("iterations / µs"), this);
  m_solver->setObjectName(QStringLiteral("trackSolverScope"));
  m_solver->addChannel(tr("iterations"), QString(), kVermillion);
  m_solver->addChannel(tr("solve time"), QStringLiteral("µs"), kPurple);
  for (ScopeWidget* s : {m_position, m_speed, m_duty, m_solver}) s->setTimeWindow(20.0);
  grid->addWidget(m_position, 0, 0, 1, 2);
  grid->addWidget(m_speed, 1, 0);
  grid->addWidget(m_duty, 1, 1);
  grid->addWidget(m_solver, 2, 0, 1, 2);
  grid->setRowStretch(0, 2);
  grid->setRowStretch(1, 1);
  grid->setRowStretch(2, 1);

  connect(m_kind, &QComboBox::currentIndexChanged, this, &TrackPage::updateControls);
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

void TrackPage::saveSettings(QSettings& settings) const {
  settings.setValue(QStringLiteral("track/reference"), referenceName());
  settings.setValue(QStringLiteral("track/amplitude"), m_amplitude->value());
  settings.setValue(QStringLiteral("track/period"), m_period->value());
  settings.setValue(QStringLiteral("track/slope"), m_slope->value());
  settings.setValue(QStringLiteral("track/csv"), m_csvPath->text());
  settings.setValue(QStringLiteral("track/preview"), m_preview->isChecked());
  settings.setValue(QStringLiteral("track/duration"), m_duration->value());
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
  QFile f(path);
  if (!f.open(QIODevice::ReadOnly | QIODevice::Text)) {
    error = QStringLiteral("%1: cannot open (%2)").arg(path, f.errorString());
    return false;
  }
  std::vector<double> time, value;
  QTextStream in(&f);
  int columns = 0;
  for (int line = 1; !in.atEnd(); ++line) {
    const QString text = in.readLine().trimmed();
    if (text.isEmpty() || text.startsWith(QLatin1Char('#'))) continue;
    const QStringList cells = text.split(QLatin1Char(','));
    std::vector<double> row;
    bool numeric = true;
    for (const QString& c : cells) {
      bool ok = false;
      row.push_back(c.trimmed().toDouble(&ok));
      numeric = numeric && ok && std::isfinite(row.back());
    }
    if (!numeric) {
      if (time.empty() && value.empty() && columns == 0) continue;  // the header row
      error = QStringLiteral("%1:%2: not a number: '%3'").arg(path).arg(line).arg(text);
      return false;
    }
    if (columns == 0) columns = static_cast<int>(row.size());
    if (static_cast<int>(row.size()) != columns || columns > 2) {
      error =
          QStringLiteral("%1:%2: expected %3 column(s) (position, or time and position), got %4")
              .arg(path)
              .arg(line)
              .arg(columns > 2 ? 2 : columns)
              .arg(row.size());
      return false;
    }
    if (columns == 2) {
      if (!time.empty() && !(row[0] > time.back())) {
        error =
            QStringLiteral("%1:%2: time %3 s does not increase").arg(path).arg(line).arg(row[0]);
        return false;
      }
      time.push_back(row[0]);
    }
    value.push_back(row.back());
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
  if (m_workspace.model() == nullptr) return fail(tr("no model: identify or load one first"));
  if (!m_workspace.hasController()) {
    return fail(tr("no controller: design one on the Control page and upload it"));
  }
  app::TrackPlan plan;
  ident::ModelFile file = *m_workspace.model();
  if (m_link->hasDeviceInfo()) file.ts = m_link->deviceInfo().controlPeriodUs * 1e-6;
  const auto discrete = file.discrete();
  if (!discrete.ok())
    return fail(tr("the model cannot be discretised: %1")
                    .arg(QString::fromStdString(discrete.error().message)));
  plan.model = discrete.value();
  plan.mpc = m_workspace.controller();
  plan.mpc.flags &= static_cast<std::uint8_t>(~protocol::SetMpc::kFlagReferencePreview);
  if (m_preview->isChecked()) plan.mpc.flags |= protocol::SetMpc::kFlagReferencePreview;
  plan.estimator = m_workspace.estimator();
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
  connect(m_run, &app::RunRecorder::progress, this,
          [this](double f) { m_progress->setValue(static_cast<int>(f * 1000)); });
  m_runReference = plan.reference;
  m_runTs = app::controlPeriodS(m_link);
  m_haveFirst = false;
  for (ScopeWidget* s : {m_position, m_speed, m_duty, m_solver}) s->clear();
  m_metrics = {};
  m_metricsLabel->clear();
  m_progress->setValue(0);
  const QString estimator =
      plan.estimator.kind == protocol::EstimatorKind::kKalman ? tr("Kalman") : tr("sensorless");
  m_lastSummary = tr("tracking, %1, %2 s, %3 estimator%4")
                      .arg(referenceName())
                      .arg(plan.duration)
                      .arg(estimator)
                      .arg(m_preview->isChecked() ? tr(", reference preview") : QString());
  QString error;
  const QList<QPair<QString, QString>> meta{{QStringLiteral("reference"), referenceName()},
                                            {QStringLiteral("estimator"), estimator}};
  if (!m_run->startTracking(plan, path, meta, error)) return fail(error);
  m_lastPath = path;
  const QStringList limits = app::workflow::deviceModelLimits(file);
  setStatus(tr("Running: %1 → %2").arg(m_lastSummary, QFileInfo(path).fileName()) +
                (limits.isEmpty() ? QString()
                                  : tr(". Warning: %1").arg(limits.join(QStringLiteral("; ")))),
            !limits.isEmpty());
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
  const double time = static_cast<double>(t.sampleIndex - m_firstSample) * m_runTs;
  m_position->appendAll(time, {t.reference, t.estimatedPosition, t.measuredPosition});
  m_speed->appendAll(time, {t.estimatedSpeed, t.measuredSpeed});
  m_duty->append(0, time, t.u);
  m_solver->appendAll(time,
                      {static_cast<double>(t.qpIterations), static_cast<double>(t.solveTimeUs)});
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
  QStringList lines;
  if (m_metrics.contains("final_error_m")) {
    lines << tr("Rise time %1 s, overshoot %2 %, settling %3 s, final error %4 m")
                 .arg(number(m_metrics, "rise_time_s", 2),
                      number(m_metrics, "overshoot_percent", 1),
                      number(m_metrics, "settling_time_s", 2),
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
  }
  m_metricsLabel->setText(lines.join(QLatin1Char('\n')));
  const QString file = QFileInfo(outcome.path).fileName();
  switch (outcome.status) {
    case app::RunOutcome::Status::kCompleted:
      setStatus(tr("Done: %1 rows in %2.").arg(outcome.rows).arg(file), false);
      break;
    case app::RunOutcome::Status::kAborted:
      setStatus(tr("Stopped: the motor is idle; %1 rows kept in %2.").arg(outcome.rows).arg(file),
                false);
      break;
    case app::RunOutcome::Status::kFailed:
      setStatus(
          tr("Run ended: %1. %2 rows kept in %3.").arg(outcome.message).arg(outcome.rows).arg(file),
          true);
      break;
  }
  updateControls();
  emit trackingFinished(outcome);
}

void TrackPage::onLinkChanged(app::DeviceLink* link) {
  m_link = link;
  if (link != nullptr) {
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
  m_start->setEnabled(!running && connected && m_workspace.model() != nullptr &&
                      m_workspace.hasController());
  m_stop->setEnabled(running);
  const Reference k = reference();
  m_amplitude->setEnabled(k != Reference::kRamp && k != Reference::kCsv);
  m_period->setEnabled(k == Reference::kSine || k == Reference::kSquare);
  m_slope->setEnabled(k == Reference::kRamp);
  m_csvPath->setEnabled(k == Reference::kCsv);
  m_csvBrowse->setEnabled(k == Reference::kCsv);
  for (QWidget* w : std::initializer_list<QWidget*>{m_kind, m_preview, m_duration})
    w->setEnabled(!running);
}

}  // namespace motorlab::ui
