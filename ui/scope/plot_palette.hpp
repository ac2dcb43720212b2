// How every plot of MotorLab looks: the pages' plots, the real-time scopes and the replication
// report's figures (ui/report) draw their series with the same pens, so reference, estimate and
// encoder read the same everywhere.
//
// - seriesPen(): one pen per kind of series (what the line is, not where it is drawn).
// - putLegendAbove(): the legend in one row above the axis rect, outside the data.
// - applyPlotPalette(): background, axes, grid, legend and title text from the widget's Base and
//   Text colours, so plots read in the light and the dark theme alike. PalettePlot re-applies it
//   when the palette changes (a theme switch at run time).
#pragma once

#include <qcustomplot.h>

namespace motorlab::ui {

// Okabe–Ito colours for data series: distinguishable for colour-blind readers, on light and dark
// backgrounds.
namespace series {
inline const QColor kBlue{0, 114, 178};
inline const QColor kOrange{230, 159, 0};
inline const QColor kGreen{0, 158, 115};
inline const QColor kVermillion{213, 94, 0};
inline const QColor kSky{86, 180, 233};
inline const QColor kPurple{204, 121, 167};
inline const QColor kGrey{128, 128, 128};
}  // namespace series

// What a series shows. The reference is grey and dashed (the target, not a measurement), the
// encoder (the truth) blue and thick, the estimate vermillion, the linear model's prediction
// purple and dashed, the running design's prediction a faint grey (the background a new
// preview is compared with).
enum class SeriesKind {
  kReference,
  kEncoder,
  kEstimate,
  kModel,
  kRunning,
  kDuty,
  kIterations,
  kSolveTime,
  kResidual,
  kOther,
};

// variant > 0: a further series of the same kind in one plot (e.g. "encoder, preview" beside
// "encoder, no preview"), drawn in a neighbouring colour.
QPen seriesPen(SeriesKind kind, int variant = 0);
// A kind from a series name, for figures that name their series ("reference", "estimate,
// preview", "encoder feedback", "measured", "model", "u").
SeriesKind seriesKindOf(const QString& name);

// Moves the plot's legend out of the axis rect into a row above it, its items side by side.
void putLegendAbove(QCustomPlot& plot);

// gridStyle: the real-time scopes keep solid grid lines (dashed ones are slow to raster).
void applyPlotPalette(QCustomPlot& plot, const QPalette& palette,
                      Qt::PenStyle gridStyle = Qt::DotLine);

// The value axes get as many ticks as their height has room for (at most the default five), so
// a short plot (the Track page's speed and duty scopes, the Identify page's speed) shows a few
// readable labels instead of seven on top of each other. Re-evaluated after every layout.
void keepTickLabelsApart(QCustomPlot& plot);

// Applies the palette (and keeps applying it on a theme switch) and keepTickLabelsApart().
class PalettePlot : public QCustomPlot {
  Q_OBJECT

 public:
  explicit PalettePlot(QWidget* parent = nullptr);

 protected:
  void changeEvent(QEvent* event) override;
};

}  // namespace motorlab::ui
