// The replication report's figures (the paper's Figs 2-4 and 6-8 and the encoder-feedback
// comparison), drawn with QCustomPlot offscreen into PNGs. Drawing is presentation, so it sits
// in ui/; app/workflow builds the data (FigureData) and motorlab-cli passes savePng to
// app::workflow::replicate as its renderer.
//
// QCustomPlot renders through QPainter on a QPixmap, so a QApplication must exist; with no
// display, makeApplication() picks Qt's offscreen platform.
#pragma once

#include <QSize>
#include <QString>
#include <memory>

class QCoreApplication;

namespace motorlab::app::workflow {
struct FigureData;
struct Step;
}  // namespace motorlab::app::workflow

namespace motorlab::report {

// The PNG's size in pixels for a figure with this many panels stacked under a title.
QSize figureSize(int panels);

// Draws the figure (a title, then each panel with its series and a legend, sharing the time
// axis) and saves it as a PNG at figureSize(). Fails, naming the figure, on an empty figure,
// a series longer than the time axis, or a file that cannot be written.
app::workflow::Step savePng(const app::workflow::FigureData& figure, const QString& path);

// A QApplication for drawing; on Qt's offscreen platform when neither DISPLAY nor
// WAYLAND_DISPLAY is set and QT_QPA_PLATFORM does not choose one.
std::unique_ptr<QCoreApplication> makeApplication(int& argc, char** argv);

}  // namespace motorlab::report
