#include "ui/scope/scope_widget.hpp"

#include <qcustomplot.h>
#include <QComboBox>
#include <QFile>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QLabel>
#include <QTextStream>
#include <QToolButton>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>
#include <limits>

#include "ui/scope/plot_palette.hpp"

namespace motorlab::ui {

namespace {
const auto kTimeOf = [](const ScopeSample& s) { return s.t; };

QString formatValue(double v) {
  if (!std::isfinite(v)) return QStringLiteral("—");
  return QString::number(v, 'g', 5);
}
}  // namespace

ScopeWidget::ScopeWidget(const QString& title, const QString& valueUnit, QWidget* parent,
                         std::size_t capacityPerChannel)
    : QWidget(parent), m_title(title), m_valueUnit(valueUnit), m_capacity(capacityPerChannel) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->setSpacing(2);

  auto* bar = new QHBoxLayout;
  bar->setContentsMargins(4, 0, 4, 0);
  auto* titleLabel = new QLabel(QStringLiteral("<b>%1</b>").arg(title.toHtmlEscaped()), this);
  titleLabel->setObjectName(QStringLiteral("scopeTitle"));
  bar->addWidget(titleLabel);
  m_readout = new QLabel(this);
  m_readout->setObjectName(QStringLiteral("scopeReadout"));
  m_readout->setToolTip(tr("Cursor readout: time [s] and each channel's value under the mouse"));
  m_readout->setTextInteractionFlags(Qt::TextSelectableByMouse);
  // Long readouts are cut at the tool bar, never widen the scope.
  m_readout->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Preferred);
  m_readout->setMinimumWidth(0);
  bar->addWidget(m_readout, 1);

  const auto makeButton = [&](const QString& text, const QString& name, const QString& tip) {
    auto* b = new QToolButton(this);
    b->setText(text);
    b->setObjectName(name);
    b->setToolTip(tip);
    b->setAutoRaise(true);
    bar->addWidget(b);
    return b;
  };
  m_pauseButton = makeButton(tr("Pause"), QStringLiteral("scopePause"),
                             tr("Freeze the display; capture continues"));
  m_pauseButton->setCheckable(true);
  connect(m_pauseButton, &QToolButton::toggled, this, [this](bool on) { setPaused(on); });
  m_span = new QComboBox(this);
  m_span->setObjectName(QStringLiteral("scopeSpan"));
  m_span->setToolTip(tr("Time span shown while following the latest samples [s]"));
  for (double seconds : {1.0, 5.0, 10.0, 30.0, 60.0, 120.0, 600.0})
    m_span->addItem(seconds < 60 ? tr("%1 s").arg(seconds) : tr("%1 min").arg(seconds / 60),
                    seconds);
  m_span->setCurrentIndex(m_span->findData(10.0));
  connect(m_span, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int i) {
    setTimeWindow(m_span->itemData(i).toDouble());
    setFollow(true);
  });
  bar->addWidget(m_span);
  m_followButton = makeButton(tr("Follow"), QStringLiteral("scopeFollow"),
                              tr("Follow the latest samples (the last %1 s); wheel or drag on "
                                 "the plot zooms or pans and stops following")
                                  .arg(m_window));
  m_followButton->setCheckable(true);
  m_followButton->setChecked(true);
  connect(m_followButton, &QToolButton::toggled, this, [this](bool on) { setFollow(on); });
  auto* png = makeButton(tr("PNG…"), QStringLiteral("scopeExportPng"),
                         tr("Export the visible range as a PNG image"));
  connect(png, &QToolButton::clicked, this, &ScopeWidget::exportPngInteractive);
  auto* csv = makeButton(tr("CSV…"), QStringLiteral("scopeExportCsv"),
                         tr("Export the samples of the visible range as CSV (time in s)"));
  connect(csv, &QToolButton::clicked, this, &ScopeWidget::exportCsvInteractive);
  layout->addLayout(bar);

  m_plot = new QCustomPlot(this);
  m_plot->setObjectName(QStringLiteral("scopePlot"));
  m_plot->setMinimumHeight(120);
  m_plot->setNotAntialiasedElements(QCP::aeAll);  // speed: aliased lines at ~2 points/pixel
  m_plot->setNoAntialiasingOnDrag(true);
  m_plot->setPlottingHint(QCP::phFastPolylines, true);  // one polyline per graph
  m_plot->setInteractions(QCP::iRangeDrag | QCP::iRangeZoom);
  m_plot->axisRect()->setRangeDrag(Qt::Horizontal);
  m_plot->axisRect()->setRangeZoom(Qt::Horizontal);
  m_plot->xAxis->setLabel(tr("time [s]"));
  m_plot->yAxis->setLabel(valueUnit);
  m_plot->legend->setFont(font());
  m_plot->legend->setRowSpacing(0);
  putLegendAbove(*m_plot);
  keepTickLabelsApart(*m_plot);
  m_plot->xAxis->setRange(0, m_window);
  m_cursor = new QCPItemStraightLine(m_plot);
  m_cursor->setVisible(false);
  m_cursor->setSelectable(false);
  layout->addWidget(m_plot, 1);

  connect(m_plot, &QCustomPlot::mouseWheel, this, [this](QWheelEvent*) { userChangedView(); });
  connect(m_plot, &QCustomPlot::mouseMove, this, &ScopeWidget::onMouseMove);
  connect(m_plot->xAxis, qOverload<const QCPRange&>(&QCPAxis::rangeChanged), this,
          [this](const QCPRange&) {
            if (!m_settingRange) m_dirty = true;  // a user pan/zoom: re-decimate
          });

  applyPalette();
  m_timer.setTimerType(Qt::PreciseTimer);
  connect(&m_timer, &QTimer::timeout, this, &ScopeWidget::onTimer);
  m_timer.start(1000 / m_maxRate);
}

ScopeWidget::~ScopeWidget() = default;

int ScopeWidget::addChannel(const QString& name, const QString& unit, const QPen& pen,
                            Axis axis) {
  auto ch = std::make_unique<Channel>(
      Channel{name, unit, RingBuffer<ScopeSample>(m_capacity),
              RingBuffer<ScopeBlock>(m_capacity / kBlockSamples + 1), BlockBuilder{}});
  ch->axis = axis;
  QCPAxis* valueAxis = axis == Axis::kRight ? m_plot->yAxis2 : m_plot->yAxis;
  if (axis == Axis::kRight) {
    m_plot->yAxis2->setVisible(true);
    applyPalette();  // the new axis in the palette's colours
  }
  ch->graph = m_plot->addGraph(m_plot->xAxis, valueAxis);
  ch->graph->setName(unit.isEmpty() ? name : QStringLiteral("%1 [%2]").arg(name, unit));
  ch->graph->setPen(pen);
  ch->graph->setAdaptiveSampling(false);  // we decimate ourselves
  m_channels.push_back(std::move(ch));
  m_dirty = true;
  return static_cast<int>(m_channels.size()) - 1;
}

void ScopeWidget::setAxisLabel(Axis axis, const QString& label) {
  QCPAxis* a = axis == Axis::kRight ? m_plot->yAxis2 : m_plot->yAxis;
  a->setLabel(label);
  if (axis == Axis::kRight) a->setVisible(true);
  m_dirty = true;
}

void ScopeWidget::setValueRange(Axis axis, double lo, double hi) {
  m_fixed[axis == Axis::kRight ? 1 : 0] = {lo, hi};
  m_dirty = true;
}

QString ScopeWidget::channelName(int channel) const {
  return m_channels.at(static_cast<std::size_t>(channel))->name;
}

void ScopeWidget::setChannelName(int channel, const QString& name) {
  Channel& ch = *m_channels.at(static_cast<std::size_t>(channel));
  ch.name = name;
  ch.graph->setName(ch.unit.isEmpty() ? name : QStringLiteral("%1 [%2]").arg(name, ch.unit));
  m_dirty = true;
}

const RingBuffer<ScopeSample>& ScopeWidget::buffer(int channel) const {
  return m_channels.at(static_cast<std::size_t>(channel))->buffer;
}

void ScopeWidget::append(int channel, double t, double value) {
  if (channel < 0 || channel >= channelCount()) return;
  m_channels[static_cast<std::size_t>(channel)]->push({t, value});
  if (!m_paused) m_dirty = true;
}

void ScopeWidget::appendAll(double t, const std::vector<double>& values) {
  const std::size_t n = std::min(values.size(), m_channels.size());
  for (std::size_t i = 0; i < n; ++i) m_channels[i]->push({t, values[i]});
  if (!m_paused) m_dirty = true;
}

void ScopeWidget::clear() {
  for (auto& ch : m_channels) {
    ch->buffer.clear();
    ch->blocks.clear();
    ch->builder.clear();
    ch->graph->data()->clear();
  }
  m_frozenAt = 0;
  m_dirty = true;
}

double ScopeWidget::latestTime() const {
  if (m_paused) return m_frozenAt;
  double latest = -std::numeric_limits<double>::infinity();
  for (const auto& ch : m_channels)
    if (!ch->buffer.empty()) latest = std::max(latest, ch->buffer.back().t);
  return std::isfinite(latest) ? latest : 0.0;
}

void ScopeWidget::setTimeWindow(double seconds) {
  m_window = std::max(seconds, 1e-3);
  // The selector names the span shown: a span it does not offer yet joins it, in order.
  const QSignalBlocker block(m_span);
  int i = m_span->findData(m_window);
  if (i < 0) {
    int at = 0;
    while (at < m_span->count() && m_span->itemData(at).toDouble() < m_window) ++at;
    const QString label = m_window >= 60 && std::fmod(m_window, 60.0) == 0
                              ? tr("%1 min").arg(m_window / 60)
                              : tr("%1 s").arg(m_window);
    m_span->insertItem(at, label, m_window);
    i = at;
  }
  m_span->setCurrentIndex(i);
  m_dirty = true;
}

void ScopeWidget::setFollow(bool on) {
  if (on == m_follow) return;
  m_follow = on;
  {
    const QSignalBlocker block(m_followButton);
    m_followButton->setChecked(on);
  }
  m_dirty = true;
  emit followChanged(on);
}

void ScopeWidget::setPaused(bool on) {
  if (on == m_paused) return;
  if (on) m_frozenAt = latestTime();
  m_paused = on;
  {
    const QSignalBlocker block(m_pauseButton);
    m_pauseButton->setChecked(on);
  }
  m_pauseButton->setText(on ? tr("Resume") : tr("Pause"));
  m_dirty = true;
  emit pausedChanged(on);
}

double ScopeWidget::earliestTime() const {
  double earliest = std::numeric_limits<double>::infinity();
  for (const auto& ch : m_channels)
    if (!ch->buffer.empty()) earliest = std::min(earliest, ch->buffer.front().t);
  return std::isfinite(earliest) ? earliest : 0.0;
}

double ScopeWidget::visibleStart() const {
  if (m_follow) {
    // Until a whole window is captured, the window starts at the first sample.
    const double latest = latestTime();
    return std::max(latest - m_window, std::min(earliestTime(), latest));
  }
  return m_plot->xAxis->range().lower;
}

double ScopeWidget::visibleEnd() const {
  if (m_follow) return visibleStart() + m_window;
  return m_plot->xAxis->range().upper;
}

void ScopeWidget::setVisibleRange(double t0, double t1) {
  setFollow(false);
  m_settingRange = true;
  m_plot->xAxis->setRange(t0, t1);
  m_settingRange = false;
  m_dirty = true;
}

void ScopeWidget::setMaxRedrawRate(int hz) {
  m_maxRate = std::clamp(hz, 1, 240);
  m_timer.start(std::max(1, 1000 / m_maxRate));
}

void ScopeWidget::userChangedView() {
  setFollow(false);
}

void ScopeWidget::onTimer() {
  if (!isVisible()) return;
  redrawNow();
}

bool ScopeWidget::redrawNow() {
  if (!m_dirty) return false;
  m_dirty = false;
  const double t1 = visibleEnd();
  const double t0 = visibleStart();
  const double tLimit = m_paused ? m_frozenAt : std::numeric_limits<double>::infinity();
  const auto columns = static_cast<std::size_t>(std::max(1, m_plot->axisRect()->width()));
  double yMin[2] = {std::numeric_limits<double>::infinity(),
                    std::numeric_limits<double>::infinity()};
  double yMax[2] = {-yMin[0], -yMin[0]};
  for (auto& ch : m_channels) {
    const int side = ch->axis == Axis::kRight ? 1 : 0;
    const double end = std::min(t1, tLimit);
    const auto key = [](const ScopeSample& x) { return x.t; };
    const std::size_t inRange = ch->buffer.upperBound(end, key) - ch->buffer.lowerBound(t0, key);
    // At least 2 blocks per pixel column: decimate from the block summaries (a column's edge
    // is then off by less than half a column; blocks are disjoint and in order, so the
    // points stay sorted by time).
    if (inRange >= 2 * kBlockSamples * columns)
      decimateMinMaxBlocks(ch->blocks, ch->buffer, t0, end, columns, m_scratch);
    else
      decimateMinMax(ch->buffer, t0, end, columns, m_scratch);
    if (m_paused)  // drop the neighbour after the frozen edge
      while (!m_scratch.empty() && m_scratch.back().t > tLimit) m_scratch.pop_back();
    QVector<QCPGraphData> points(static_cast<qsizetype>(m_scratch.size()));
    for (std::size_t i = 0; i < m_scratch.size(); ++i) {
      points[static_cast<qsizetype>(i)] = QCPGraphData(m_scratch[i].t, m_scratch[i].v);
      if (std::isfinite(m_scratch[i].v) && m_scratch[i].t >= t0 && m_scratch[i].t <= t1) {
        yMin[side] = std::min(yMin[side], m_scratch[i].v);
        yMax[side] = std::max(yMax[side], m_scratch[i].v);
      }
    }
    ch->graph->data()->set(points, true);
  }
  m_settingRange = true;
  if (m_follow) m_plot->xAxis->setRange(t0, t1);
  QCPAxis* axes[2] = {m_plot->yAxis, m_plot->yAxis2};
  for (int side = 0; side < 2; ++side) {
    if (m_fixed[side].on()) {
      axes[side]->setRange(m_fixed[side].lo, m_fixed[side].hi);
    } else if (std::isfinite(yMin[side])) {
      const double span = yMax[side] - yMin[side];
      const double pad =
          span > 0 ? 0.05 * span : std::max(std::abs(yMax[side]) * 0.05, 0.5);
      axes[side]->setRange(yMin[side] - pad, yMax[side] + pad);
    }
  }
  m_settingRange = false;
  m_plot->replot();
  ++m_redraws;
  return true;
}

std::size_t ScopeWidget::plottedPointCount() const {
  std::size_t n = 0;
  for (const auto& ch : m_channels) n += static_cast<std::size_t>(ch->graph->data()->size());
  return n;
}

QString ScopeWidget::readoutAt(double t) const {
  QStringList parts{QStringLiteral("t = %1 s").arg(t, 0, 'f', 3)};
  for (const auto& ch : m_channels) {
    const auto& b = ch->buffer;
    if (b.empty()) continue;
    std::size_t i = b.lowerBound(t, kTimeOf);
    if (i == b.size()) i = b.size() - 1;
    if (i > 0 && std::abs(b[i - 1].t - t) <= std::abs(b[i].t - t)) --i;
    if (m_paused && b[i].t > m_frozenAt) continue;
    parts << QStringLiteral("%1 = %2%3")
                 .arg(ch->name, formatValue(b[i].v),
                      ch->unit.isEmpty() ? QString() : QStringLiteral(" ") + ch->unit);
  }
  return parts.join(QStringLiteral("   "));
}

void ScopeWidget::onMouseMove(QMouseEvent* event) {
  if (event->buttons() & Qt::LeftButton) userChangedView();  // a drag pans
  const QPointF pos = event->position();
  if (!m_plot->axisRect()->rect().contains(pos.toPoint())) {
    m_cursor->setVisible(false);
    m_readout->clear();
    m_plot->replot(QCustomPlot::rpQueuedReplot);
    return;
  }
  const double t = m_plot->xAxis->pixelToCoord(pos.x());
  m_cursor->point1->setCoords(t, 0);
  m_cursor->point2->setCoords(t, 1);
  m_cursor->setVisible(true);
  m_readout->setText(readoutAt(t));
  m_plot->replot(QCustomPlot::rpQueuedReplot);
}

void ScopeWidget::fail(const QString& message) {
  m_error = message;
  emit errorOccurred(message);
}

bool ScopeWidget::exportPng(const QString& path) {
  m_dirty = true;
  redrawNow();
  // A scope never shown has no layout yet: export at 800 x 400 then.
  const bool laidOut = m_plot->isVisible() && m_plot->width() >= 50 && m_plot->height() >= 50;
  if (!m_plot->savePng(path, laidOut ? m_plot->width() : 800, laidOut ? m_plot->height() : 400)) {
    fail(tr("cannot write %1").arg(path));
    return false;
  }
  return true;
}

bool ScopeWidget::exportCsv(const QString& path) {
  QFile file(path);
  if (!file.open(QIODevice::WriteOnly | QIODevice::Truncate | QIODevice::Text)) {
    fail(tr("cannot write %1: %2").arg(path, file.errorString()));
    return false;
  }
  const double t0 = visibleStart();
  const double t1 = m_paused ? std::min(visibleEnd(), m_frozenAt) : visibleEnd();
  QTextStream out(&file);
  out << "# " << m_title << ", visible range " << QString::number(t0, 'f', 6) << " .. "
      << QString::number(t1, 'f', 6) << " s\n";
  out << "time_s";
  for (const auto& ch : m_channels) {
    QString name = ch->name;
    name.replace(QLatin1Char(','), QLatin1Char(' '));
    out << ',' << name;
    if (!ch->unit.isEmpty()) out << " [" << ch->unit << ']';
  }
  out << '\n';
  // Rows at the union of the channels' sample times; a channel without a sample at a row's
  // time leaves its cell empty (channels fed by appendAll share every time).
  std::vector<std::size_t> idx(m_channels.size()), end(m_channels.size());
  for (std::size_t c = 0; c < m_channels.size(); ++c) {
    idx[c] = m_channels[c]->buffer.lowerBound(t0, kTimeOf);
    end[c] = m_channels[c]->buffer.upperBound(t1, kTimeOf);
  }
  for (;;) {
    double t = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < m_channels.size(); ++c)
      if (idx[c] < end[c]) t = std::min(t, m_channels[c]->buffer[idx[c]].t);
    if (!std::isfinite(t)) break;
    out << QString::number(t, 'g', 12);
    for (std::size_t c = 0; c < m_channels.size(); ++c) {
      out << ',';
      const auto& b = m_channels[c]->buffer;
      if (idx[c] < end[c] && b[idx[c]].t == t) {
        out << QString::number(b[idx[c]].v, 'g', 9);
        ++idx[c];
      }
    }
    out << '\n';
  }
  out.flush();
  if (file.error() != QFileDevice::NoError) {
    fail(tr("cannot write %1: %2").arg(path, file.errorString()));
    return false;
  }
  return true;
}

void ScopeWidget::exportPngInteractive() {
  const QString path = QFileDialog::getSaveFileName(
      this, tr("Export plot as PNG"), m_title + QStringLiteral(".png"), tr("PNG images (*.png)"));
  if (!path.isEmpty()) exportPng(path);
}

void ScopeWidget::exportCsvInteractive() {
  const QString path =
      QFileDialog::getSaveFileName(this, tr("Export visible samples as CSV"),
                                   m_title + QStringLiteral(".csv"), tr("CSV files (*.csv)"));
  if (!path.isEmpty()) exportCsv(path);
}

void ScopeWidget::changeEvent(QEvent* event) {
  if (event->type() == QEvent::PaletteChange) applyPalette();
  QWidget::changeEvent(event);
}

void ScopeWidget::applyPalette() {
  const QPalette pal = palette();
  applyPlotPalette(*m_plot, pal, Qt::SolidLine);
  QColor cursor = pal.color(QPalette::Highlight);
  m_cursor->setPen(QPen(cursor, 1, Qt::DashLine));
  m_dirty = true;
}

}  // namespace motorlab::ui
