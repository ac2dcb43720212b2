#include "ui/scope/plot_palette.hpp"

#include <algorithm>

namespace motorlab::ui {

using namespace series;

QPen seriesPen(SeriesKind kind, int variant) {
  const bool other = variant > 0;
  switch (kind) {
    case SeriesKind::kReference:
      return QPen(other ? kOrange : kGrey, 1.6, Qt::DashLine);
    case SeriesKind::kEncoder:
      return QPen(other ? kSky : kBlue, 2.2);
    case SeriesKind::kEstimate:
      return QPen(other ? kOrange : kVermillion, 1.6, other ? Qt::DashLine : Qt::SolidLine);
    case SeriesKind::kModel:
      return QPen(other ? kGreen : kPurple, 1.6, Qt::DashLine);
    case SeriesKind::kRunning: {
      QColor c = kGrey;
      c.setAlpha(150);
      return QPen(c, 3.0);
    }
    case SeriesKind::kDuty:
      return QPen(other ? kOrange : kGreen, 1.2);
    case SeriesKind::kIterations:
      return QPen(kSky, 1.2);
    case SeriesKind::kSolveTime:
      return QPen(kPurple, 1.2);
    case SeriesKind::kResidual:
      return QPen(other ? kVermillion : kOrange, 1.0);
    case SeriesKind::kOther:
      break;
  }
  return QPen(other ? kSky : kGreen, 1.4);
}

SeriesKind seriesKindOf(const QString& name) {
  const QString n = name.toLower();
  if (n.startsWith(QLatin1String("reference"))) return SeriesKind::kReference;
  if (n.startsWith(QLatin1String("estimate"))) return SeriesKind::kEstimate;
  if (n.startsWith(QLatin1String("encoder")) || n.startsWith(QLatin1String("measured")))
    return SeriesKind::kEncoder;
  if (n.startsWith(QLatin1String("model"))) return SeriesKind::kModel;
  if (n == QLatin1String("u") || n.startsWith(QLatin1String("duty"))) return SeriesKind::kDuty;
  return SeriesKind::kOther;
}

void putLegendAbove(QCustomPlot& plot) {
  QCPLegend* legend = plot.legend;
  QCPAxisRect* rect = plot.axisRect();
  if (legend == nullptr || rect == nullptr) return;
  // The legend lives in the axis rect's inset layout by default; take it out of there.
  QCPLayoutInset* inset = rect->insetLayout();
  for (int i = 0; i < inset->elementCount(); ++i) {
    if (inset->elementAt(i) == legend) {
      inset->take(legend);
      inset->simplify();
      break;
    }
  }
  // Right above the axis rect (below a title row, when the plot has one), packed to the left:
  // an empty element beside it takes the rest of the row.
  int row = 0;
  for (; row < plot.plotLayout()->rowCount(); ++row) {
    if (plot.plotLayout()->element(row, 0) == rect) break;
  }
  plot.plotLayout()->insertRow(row);
  auto* strip = new QCPLayoutGrid;
  plot.plotLayout()->addElement(row, 0, strip);
  plot.plotLayout()->setRowStretchFactor(row, 0.001);
  strip->addElement(0, 0, legend);
  strip->addElement(0, 1, new QCPLayoutElement(&plot));
  strip->setColumnStretchFactor(0, 0.001);
  strip->setMargins(QMargins(0, 0, 0, 0));
  legend->setWrap(3);  // narrow plots stay narrow: a fourth item starts a second row
  legend->setFillOrder(QCPLayoutGrid::foColumnsFirst, true);
  legend->setMargins(QMargins(2, 0, 2, 0));
  legend->setBorderPen(Qt::NoPen);
  legend->setBrush(Qt::NoBrush);
  legend->setVisible(true);
}

void applyPlotPalette(QCustomPlot& plot, const QPalette& palette, Qt::PenStyle gridStyle) {
  const QColor bg = palette.color(QPalette::Base);
  const QColor fg = palette.color(QPalette::Text);
  QColor grid = fg;
  grid.setAlpha(50);
  plot.setBackground(bg);
  plot.legend->setTextColor(fg);
  // A legend inside the data keeps a translucent box; one above the data needs none.
  if (qobject_cast<QCPLayoutInset*>(plot.legend->layout()) != nullptr) {
    QColor legendBg = bg;
    legendBg.setAlpha(200);
    plot.legend->setBrush(QBrush(legendBg));
    plot.legend->setBorderPen(QPen(grid));
  }
  for (int i = 0; i < plot.plotLayout()->elementCount(); ++i) {
    if (auto* title = qobject_cast<QCPTextElement*>(plot.plotLayout()->elementAt(i))) {
      title->setTextColor(fg);
    }
  }
  for (QCPAxisRect* rect : plot.axisRects()) {
    for (QCPAxis* axis : rect->axes()) {
      axis->setBasePen(QPen(fg));
      axis->setTickPen(QPen(fg));
      axis->setSubTickPen(QPen(fg));
      axis->setTickLabelColor(fg);
      axis->setLabelColor(fg);
      axis->grid()->setPen(QPen(grid, 0, gridStyle));
    }
  }
}

void keepTickLabelsApart(QCustomPlot& plot) {
  QObject::connect(&plot, &QCustomPlot::afterLayout, &plot, [&plot] {
    bool changed = false;
    for (QCPAxisRect* rect : plot.axisRects()) {
      for (QCPAxis* axis : rect->axes(QCPAxis::atLeft | QCPAxis::atRight)) {
        // A label every 2.5 text lines: the ticker's rounding to 1, 2, 2.5 or 5 may add a tick
        // or two, and they stay a line apart.
        const int line = QFontMetrics(axis->tickLabelFont()).height();
        const int fits = std::clamp(rect->height() * 2 / (5 * std::max(1, line)), 2, 5);
        if (axis->ticker()->tickCount() != fits) {
          axis->ticker()->setTickCount(fits);
          changed = true;
        }
      }
    }
    // The ticks of this replot are already made: the next one uses the new count.
    if (changed) plot.replot(QCustomPlot::rpQueuedReplot);
  });
}

PalettePlot::PalettePlot(QWidget* parent) : QCustomPlot(parent) {
  applyPlotPalette(*this, palette());
  keepTickLabelsApart(*this);
}

void PalettePlot::changeEvent(QEvent* event) {
  if (event->type() == QEvent::PaletteChange) {
    applyPlotPalette(*this, palette());
    replot(QCustomPlot::rpQueuedReplot);
  }
  QCustomPlot::changeEvent(event);
}

}  // namespace motorlab::ui
