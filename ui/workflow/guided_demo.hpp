// GuidedDemo: the operator's workflow played through the real pages on the connected device,
// one step after the other: two random-PWM experiments (estimation, validation), an order-4
// fit accepted as the model, the Table 1 MPC designed (its preview shown) and uploaded, a 2 m
// step and a 2 m sine tracked. Each step waits `pauseMs` on its page before it starts and
// after it ends, so that a viewer can follow. `motorlab --demo` runs it (and --screenshot grabs
// the pages when it is done), so a new user sees every page with real content; each step is
// logged, and the first failure (or 15 minutes without an end) ends it, with finished()
// emitted once.
#pragma once

#include <QObject>
#include <QString>

namespace motorlab::ui {

class MainWindow;

class GuidedDemo : public QObject {
  Q_OBJECT

 public:
  explicit GuidedDemo(MainWindow& window, QObject* parent = nullptr);

  // Starts once the current link has its HELLO_ACK. Experiments of `seconds` each.
  void start(double experimentSeconds = 60.0, int pauseMs = 2500);

 signals:
  void finished(bool ok, const QString& message);

 private:
  void runExperiment(unsigned seed);
  void onExperimentDone(unsigned seed, bool ok, const QString& message, const QString& path);
  void fit();
  void design();
  void upload();
  void track(bool sine);
  // Runs next after the pause (unless the demo has ended meanwhile).
  void after(void (GuidedDemo::*next)());
  void fail(const QString& message);

  MainWindow& m_window;
  QMetaObject::Connection m_pending;  // the wait for the current step's end
  bool m_done = false;
  double m_seconds = 60.0;
  int m_pauseMs = 2500;
  QString m_estimation, m_validation;
};

}  // namespace motorlab::ui
