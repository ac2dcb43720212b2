// QCustomPlot in the application's palette: background, axes, grid, legend and title text from
// the widget's Base and Text colours, so plots read in the light and the dark theme alike.
// PalettePlot re-applies it when the palette changes (a theme switch at run time).
#pragma once

#include <qcustomplot.h>

namespace motorlab::ui {

// Okabe–Ito colours for data series: distinguishable for colour-blind readers, on light and dark
// backgrounds. Every plot of the GUI draws its series in these.
namespace series {
inline const QColor kBlue{0, 114, 178};
inline const QColor kOrange{230, 159, 0};
inline const QColor kGreen{0, 158, 115};
inline const QColor kVermillion{213, 94, 0};
inline const QColor kSky{86, 180, 233};
inline const QColor kPurple{204, 121, 167};
}  // namespace series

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
