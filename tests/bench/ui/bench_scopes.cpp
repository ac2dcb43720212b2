// bench_ui_scopes: synthetic TELEMETRY at 1 kHz (the DESIGN.md budget; the device itself sends
// 50 Hz) into the Monitor panel's four ScopeWidgets, shown in a window, for a while; prints
// redraws per second per scope and the process CPU use (getrusage user + system over wall).
//
//   QT_QPA_PLATFORM=offscreen bench_ui_scopes [--seconds 10] [--window 10] [--prefill 0]
//                                              [--rate 1000] [--batch-ms 5]
//                                              [--size 1280x800]
//
// --prefill S fills S seconds of history first (e.g. 600 = the full 10 min ring buffer) and
// --window sets the visible time span, so "zoomed out over 10 minutes" can be measured too.
// Budget: >= 30 redraws/s per scope, < 0.5 core.
#include <sys/resource.h>

#include <QApplication>
#include <QElapsedTimer>
#include <QTimer>
#include <cmath>
#include <cstdio>

#include "ui/connect/link_manager.hpp"
#include "ui/pages/monitor_panel.hpp"
#include "ui/scope/scope_widget.hpp"

namespace {

double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

double arg(const QStringList& args, const QString& name, double fallback) {
  const int i = static_cast<int>(args.indexOf(name));
  return (i >= 0 && i + 1 < args.size()) ? args[i + 1].toDouble() : fallback;
}

motorlab::protocol::Telemetry sample(std::uint64_t k, double rateHz) {
  const double t = static_cast<double>(k) / rateHz;
  motorlab::protocol::Telemetry s;
  s.timeUs = static_cast<std::uint64_t>(std::llround(t * 1e6));
  s.sampleIndex = static_cast<std::uint32_t>(k);
  s.u = static_cast<float>(60.0 * std::sin(2.0 * M_PI * 0.7 * t) +
                           static_cast<double>((k * 2654435761u) % 1000) * 0.01);
  s.reference = static_cast<float>(2.0 * std::sin(2.0 * M_PI * 0.1 * t));
  s.estimatedPosition = s.reference + static_cast<float>(0.02 * std::sin(2.0 * M_PI * 3.0 * t));
  s.measuredPosition =
      s.estimatedPosition + static_cast<float>(static_cast<double>((k * 40503u) % 100) * 1e-4);
  s.estimatedSpeed = static_cast<float>(1.25 * std::cos(2.0 * M_PI * 0.1 * t));
  s.measuredSpeed =
      s.estimatedSpeed + static_cast<float>(static_cast<double>((k * 69069u) % 100) * 1e-3 - 0.05);
  s.qpIterations = static_cast<std::uint16_t>(k % 7);
  s.solveTimeUs = static_cast<std::uint16_t>(20 + k % 30);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  const QStringList args = QApplication::arguments();
  const double seconds = arg(args, QStringLiteral("--seconds"), 10.0);
  const double window = arg(args, QStringLiteral("--window"), 10.0);
  const double prefill = arg(args, QStringLiteral("--prefill"), 0.0);
  const double rate = arg(args, QStringLiteral("--rate"), 1000.0);
  // Samples arrive in batches, as from a link (SimLink delivers every 5 ms).
  const int batchMs = static_cast<int>(arg(args, QStringLiteral("--batch-ms"), 5.0));
  QString size = QStringLiteral("1280x800");
  if (const int i = static_cast<int>(args.indexOf(QStringLiteral("--size")));
      i >= 0 && i + 1 < args.size())
    size = args[i + 1];
  const QStringList wh = size.split(QLatin1Char('x'));

  motorlab::ui::LinkManager links;
  motorlab::ui::MonitorPanel panel(links);
  panel.resize(wh.value(0).toInt(), wh.value(1).toInt());
  for (auto* s : panel.scopes()) s->setTimeWindow(window);
  panel.show();

  std::uint64_t k = 0;
  const auto prefillCount = static_cast<std::uint64_t>(prefill * rate);
  for (; k < prefillCount; ++k) panel.addTelemetry(sample(k, rate));

  QElapsedTimer wall;
  std::uint64_t redrawsAtStart = 0;
  for (auto* s : panel.scopes()) redrawsAtStart += s->redrawCount();
  const std::uint64_t kAtStart = k;
  const double cpuAtStart = cpuSeconds();
  wall.start();
  // The producer: every batchMs, whatever samples the wall clock owes at `rate`.
  QTimer producer;
  producer.setTimerType(Qt::PreciseTimer);
  QObject::connect(&producer, &QTimer::timeout, [&] {
    const auto due = kAtStart + static_cast<std::uint64_t>(
                                    static_cast<double>(wall.nsecsElapsed()) * 1e-9 * rate);
    for (; k < due; ++k) panel.addTelemetry(sample(k, rate));
  });
  producer.start(batchMs);
  QTimer::singleShot(static_cast<int>(seconds * 1000), &app, &QApplication::quit);
  QApplication::exec();

  const double elapsed = static_cast<double>(wall.nsecsElapsed()) * 1e-9;
  const double cpu = cpuSeconds() - cpuAtStart;
  std::uint64_t redraws = 0;
  std::size_t points = 0;
  for (auto* s : panel.scopes()) {
    redraws += s->redrawCount();
    points += s->plottedPointCount();
  }
  redraws -= redrawsAtStart;
  const double perScope = static_cast<double>(redraws) / 4.0 / elapsed;
  const double samplesPerS = static_cast<double>(k - kAtStart) / elapsed;
  std::printf("platform %s, window %s, %.1f s, visible span %.0f s, prefill %.0f s\n",
              qPrintable(QApplication::platformName()), qPrintable(size), elapsed, window, prefill);
  std::printf("telemetry in: %.0f samples/s (%zu samples held per channel)\n", samplesPerS,
              panel.dutyScope()->buffer(0).size());
  std::printf("redraws: %.1f /s per scope (%.1f /s for all 4), points drawn last frame: %zu\n",
              perScope, perScope * 4, points);
  std::printf("CPU: %.3f s in %.3f s = %.1f %% of one core\n", cpu, elapsed, 100.0 * cpu / elapsed);
  const bool met = perScope >= 30.0 && cpu / elapsed < 0.5;
  std::printf("budget (>= 30 redraws/s per scope, < 50 %% of a core): %s\n",
              met ? "MET" : "NOT MET");
  return 0;
}
