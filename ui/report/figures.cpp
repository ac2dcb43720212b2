#include "ui/report/figures.hpp"

#include <qcustomplot.h>

#include <QApplication>
#include <algorithm>
#include <cmath>
#include <map>

#include "app/workflow/workflow.hpp"
#include "ui/scope/plot_palette.hpp"

namespace motorlab::report {

using app::workflow::FigureData;
using app::workflow::Step;

namespace {

constexpr int kWidth = 1200;
constexpr int kTitleHeight = 60;
constexpr int kPanelHeight = 420;

}  // namespace

QSize figureSize(int panels) {
  return {kWidth, kTitleHeight + kPanelHeight * std::max(1, panels)};
}

Step savePng(const FigureData& figure, const QString& path) {
  const auto fail = [&](const QString& why) {
    return Step::fail(app::workflow::kDataError,
                      QStringLiteral("figure %1: %2").arg(figure.name, why));
  };
  if (figure.panels.empty() || figure.t.empty()) return fail(QStringLiteral("no data to draw"));
  for (const auto& p : figure.panels) {
    for (const auto& s : p.series) {
      if (s.y.size() > figure.t.size()) {
        return fail(QStringLiteral("series '%1' has %2 samples, the time axis %3")
                        .arg(s.name)
                        .arg(s.y.size())
                        .arg(figure.t.size()));
      }
    }
  }

  QCustomPlot plot;
  plot.setAntialiasedElements(QCP::aePlottables | QCP::aeAxes);
  plot.setAutoAddPlottableToLegend(false);  // each panel has its own legend
  plot.plotLayout()->clear();
  auto* title =
      new QCPTextElement(&plot, figure.title, QFont(QStringLiteral("Sans"), 13, QFont::Bold));
  plot.plotLayout()->addElement(0, 0, title);
  auto* margins = new QCPMarginGroup(&plot);  // the panels' left edges line up
  const double tMax = figure.t.back();
  const QVector<double> t(figure.t.begin(), figure.t.end());
  int row = 1;
  for (const auto& panel : figure.panels) {
    auto* rect = new QCPAxisRect(&plot);
    plot.plotLayout()->addElement(row++, 0, rect);
    rect->setMarginGroup(QCP::msLeft | QCP::msRight, margins);
    rect->axis(QCPAxis::atLeft)->setLabel(panel.yLabel);
    rect->axis(QCPAxis::atBottom)->setLabel(figure.xLabel);
    rect->axis(QCPAxis::atBottom)->setRange(0, tMax > 0 ? tMax : 1);
    auto* legend = new QCPLegend;
    rect->insetLayout()->addElement(legend, Qt::AlignTop | Qt::AlignRight);
    legend->setLayer(QStringLiteral("legend"));
    legend->setBrush(QColor(255, 255, 255, 220));
    double lo = INFINITY, hi = -INFINITY;
    std::map<ui::SeriesKind, int> drawn;  // series of each kind so far in this panel
    for (const auto& s : panel.series) {
      QCPGraph* g = plot.addGraph(rect->axis(QCPAxis::atBottom), rect->axis(QCPAxis::atLeft));
      const auto n = static_cast<qsizetype>(s.y.size());
      g->setData(t.first(n), QVector<double>(s.y.begin(), s.y.end()), true);
      // The pages' pen for the series' kind (the same colour for the same series everywhere),
      // wide enough for print; a further series of a kind in the panel a neighbouring colour.
      const ui::SeriesKind kind = ui::seriesKindOf(s.name);
      QPen pen = ui::seriesPen(kind, drawn[kind]++);
      pen.setWidthF(std::max(pen.widthF(), 1.6));
      if (s.dashed) pen.setStyle(Qt::DashLine);
      g->setPen(pen);
      g->setName(s.name);
      legend->addItem(new QCPPlottableLegendItem(legend, g));
      for (double v : s.y) {
        if (!std::isfinite(v)) continue;
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
    if (!(lo <= hi)) lo = -1, hi = 1;
    const double pad = hi > lo ? 0.08 * (hi - lo) : 0.5;
    rect->axis(QCPAxis::atLeft)->setRange(lo - pad, hi + pad);
  }
  const QSize size = figureSize(static_cast<int>(figure.panels.size()));
  plot.resize(size);
  plot.setBackground(Qt::white);
  if (!plot.savePng(path, size.width(), size.height(), 1.0, -1)) {
    return fail(QStringLiteral("cannot write %1").arg(path));
  }
  return {};
}

std::unique_ptr<QCoreApplication> makeApplication(int& argc, char** argv) {
  if (qEnvironmentVariableIsEmpty("QT_QPA_PLATFORM") && qEnvironmentVariableIsEmpty("DISPLAY") &&
      qEnvironmentVariableIsEmpty("WAYLAND_DISPLAY")) {
    qputenv("QT_QPA_PLATFORM", "offscreen");
  }
  return std::make_unique<QApplication>(argc, argv);
}

}  // namespace motorlab::report
