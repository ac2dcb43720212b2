// A progress bar that says how long is left: "42 % · about 12 s left", from the wall time since
// start() and the fraction done (a steady task's remaining time). Every long task of the GUI
// (experiments, fits, tuning, tracking runs, flashing) shows its progress this way.
#pragma once

#include <QElapsedTimer>
#include <QString>

class QProgressBar;

namespace motorlab::ui {

class ProgressEta {
 public:
  explicit ProgressEta(QProgressBar* bar);

  void start();
  // fraction in [0, 1]; stage (optional) follows the time left.
  void update(double fraction, const QString& stage = {});
  // The bar full (or as it stands) with a closing word: "done", "cancelled", "failed".
  void finish(const QString& word, bool full);
  // "about 12 s left", "about 2 min left", or "estimating…" while too little is known.
  static QString timeLeft(double fraction, qint64 elapsedMs);

 private:
  QProgressBar* m_bar;
  QElapsedTimer m_clock;
};

}  // namespace motorlab::ui
