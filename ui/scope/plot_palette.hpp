// QCustomPlot in the application's palette: background, axes, grid, legend and title text from
// the widget's Base and Text colours, so plots read in the light and the dark theme alike.
// PalettePlot re-applies it when the palette changes (a theme switch at run time).
#pragma once

#include <qcustomplot.h>

namespace motorlab::ui {

// gridStyle: the real-time scopes keep solid grid lines (dashed ones are slow to raster).
void applyPlotPalette(QCustomPlot& plot, const QPalette& palette,
                      Qt::PenStyle gridStyle = Qt::DotLine);

class PalettePlot : public QCustomPlot {
  Q_OBJECT

 public:
  explicit PalettePlot(QWidget* parent = nullptr);

 protected:
  void changeEvent(QEvent* event) override;
};

}  // namespace motorlab::ui
