#include "ui/scope/plot_palette.hpp"

namespace motorlab::ui {

void applyPlotPalette(QCustomPlot& plot, const QPalette& palette, Qt::PenStyle gridStyle) {
  const QColor bg = palette.color(QPalette::Base);
  const QColor fg = palette.color(QPalette::Text);
  QColor grid = fg;
  grid.setAlpha(50);
  plot.setBackground(bg);
  QColor legendBg = bg;
  legendBg.setAlpha(200);  // the curves stay visible under the legend
  plot.legend->setBrush(QBrush(legendBg));
  plot.legend->setTextColor(fg);
  plot.legend->setBorderPen(QPen(grid));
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

PalettePlot::PalettePlot(QWidget* parent) : QCustomPlot(parent) {
  applyPlotPalette(*this, palette());
}

void PalettePlot::changeEvent(QEvent* event) {
  if (event->type() == QEvent::PaletteChange) {
    applyPlotPalette(*this, palette());
    replot(QCustomPlot::rpQueuedReplot);
  }
  QCustomPlot::changeEvent(event);
}

}  // namespace motorlab::ui
