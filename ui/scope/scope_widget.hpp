// ScopeWidget: a real-time scope on QCustomPlot.
//
// - Each channel keeps its own ring buffer (fixed capacity, 10 min at 1 kHz by default);
//   append() only stores, it never draws.
// - A timer redraws at a capped rate (maxRedrawRate(), 40 Hz by default) and only when
//   something changed and the widget is visible. Each redraw min/max-decimates the visible
//   range to about two points per pixel column (ui/scope/decimate.hpp), so drawing costs the
//   same at any zoom and any sample rate.
// - Pause freezes the display at the moment of pausing; capture goes on (zoom and pan still
//   work on the data held up to that moment). Resume shows everything captured meanwhile.
// - Follow latest: the time axis shows the last timeWindow() seconds (the span selector always
//   names it). Mouse wheel (zoom) or drag (pan) on the time axis turns follow off; the Follow
//   button or setFollow(true) turns it back on.
// - Two value axes: channels on the left or the right axis (e.g. QP iterations and solve time,
//   each with its own unit). Each axis fits the visible data, or keeps a fixed range
//   (setValueRange) so that a spike does not rescale it; values beyond it are cut at its edge.
// - The legend sits above the plot, outside the data.
// - The cursor readout shows the time and every channel's value under the mouse.
// - exportPng() / exportCsv() write the visible range (CSV: raw samples, not decimated).
//
// Threading: a ScopeWidget and all its data belong to the GUI thread. append() and every
// other member must be called from that thread; a producer in a worker thread posts its
// samples to the GUI thread (a queued signal) first. Nothing here locks.
#pragma once

#include <QColor>
#include <QPen>
#include <QString>
#include <QTimer>
#include <QWidget>
#include <memory>
#include <vector>

#include "ui/scope/decimate.hpp"
#include "ui/scope/ring_buffer.hpp"

class QCustomPlot;
class QCPGraph;
class QCPItemStraightLine;
class QComboBox;
class QLabel;
class QToolButton;

namespace motorlab::ui {

class ScopeWidget : public QWidget {
  Q_OBJECT

 public:
  static constexpr std::size_t kDefaultCapacity = 600'000;  // 10 min at 1 kHz

  explicit ScopeWidget(const QString& title, const QString& valueUnit, QWidget* parent = nullptr,
                       std::size_t capacityPerChannel = kDefaultCapacity);
  ~ScopeWidget() override;

  enum class Axis { kLeft, kRight };

  // Adds a channel; returns its index. Call before appending.
  int addChannel(const QString& name, const QString& unit, const QPen& pen,
                 Axis axis = Axis::kLeft);
  int addChannel(const QString& name, const QString& unit, const QColor& color) {
    return addChannel(name, unit, QPen(color, 0));  // cosmetic 1 px: the raster fast path
  }
  // The axis' label (the left one's is the constructor's valueUnit), and a fixed range [lo, hi]
  // instead of fitting the data (lo >= hi: fit again).
  void setAxisLabel(Axis axis, const QString& label);
  void setValueRange(Axis axis, double lo, double hi);
  int channelCount() const { return static_cast<int>(m_channels.size()); }
  QString channelName(int channel) const;
  void setChannelName(int channel, const QString& name);

  // Stores one sample [t in s]; times must not decrease within a channel. Cheap, no drawing.
  void append(int channel, double t, double value);
  // One sample of every channel at the same time (values.size() == channelCount()).
  void appendAll(double t, const std::vector<double>& values);
  void clear();

  const RingBuffer<ScopeSample>& buffer(int channel) const;
  std::size_t capacityPerChannel() const { return m_capacity; }

  // View.
  void setTimeWindow(double seconds);
  double timeWindow() const { return m_window; }
  void setFollow(bool on);
  bool follow() const { return m_follow; }
  void setPaused(bool on);
  bool paused() const { return m_paused; }
  // Visible time range [s].
  double visibleStart() const;
  double visibleEnd() const;
  void setVisibleRange(double t0, double t1);  // turns follow off

  // Redraw pacing [Hz], 1..240.
  void setMaxRedrawRate(int hz);
  int maxRedrawRate() const { return m_maxRate; }
  // Redraws now if anything changed (what the timer does); true if it drew.
  bool redrawNow();
  quint64 redrawCount() const { return m_redraws; }
  // Points handed to QCustomPlot for the last redraw, all channels together.
  std::size_t plottedPointCount() const;

  // The readout text for the time t (what hovering at t shows).
  QString readoutAt(double t) const;

  // Writes the visible range. False with errorString() set on failure.
  bool exportPng(const QString& path);
  bool exportCsv(const QString& path);
  QString errorString() const { return m_error; }

  QCustomPlot* plot() const { return m_plot; }

 signals:
  void followChanged(bool on);
  void pausedChanged(bool on);
  void errorOccurred(const QString& message);

 protected:
  void changeEvent(QEvent* event) override;

 private:
  struct Channel {
    QString name;
    QString unit;
    RingBuffer<ScopeSample> buffer;
    RingBuffer<ScopeBlock> blocks;  // summaries of kBlockSamples samples each
    BlockBuilder builder;
    QCPGraph* graph = nullptr;
    Axis axis = Axis::kLeft;
    void push(const ScopeSample& s) {
      buffer.push(s);
      if (builder.add(s)) blocks.push(builder.block());
    }
  };

  double earliestTime() const;  // oldest sample held over all channels
  double latestTime() const;    // newest sample over all channels (frozen while paused)
  void onTimer();
  void onMouseMove(QMouseEvent* event);
  void userChangedView();
  void applyPalette();
  void exportPngInteractive();
  void exportCsvInteractive();
  void fail(const QString& message);

  QString m_title;
  QString m_valueUnit;
  std::size_t m_capacity;
  std::vector<std::unique_ptr<Channel>> m_channels;
  QCustomPlot* m_plot = nullptr;
  QCPItemStraightLine* m_cursor = nullptr;
  QLabel* m_readout = nullptr;
  QComboBox* m_span = nullptr;
  QToolButton* m_pauseButton = nullptr;
  QToolButton* m_followButton = nullptr;
  QTimer m_timer;
  int m_maxRate = 40;
  struct FixedRange {
    double lo = 0, hi = 0;
    bool on() const { return lo < hi; }
  };
  FixedRange m_fixed[2];  // left, right
  double m_window = 10.0;
  bool m_follow = true;
  bool m_paused = false;
  double m_frozenAt = 0;  // latest time shown while paused
  bool m_dirty = true;
  bool m_settingRange = false;  // our own range changes are not the user's
  quint64 m_redraws = 0;
  std::vector<ScopeSample> m_scratch;
  QString m_error;
};

}  // namespace motorlab::ui
