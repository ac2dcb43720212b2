// IdentifyWorker: runs app::workflow::identify (the one identification pipeline, shared with
// motorlab-cli) off the GUI thread. One fit at a time runs in its own QThread (core/ident is
// pure, thread-safe code that shares nothing with the GUI). Progress comes back as queued
// signals; cancel() stops the refinement within one residual evaluation.
//
// Threading: construct, start, cancel and read results from the GUI thread; signals arrive
// there too. The destructor cancels a running fit and waits for it.
#pragma once

#include <QObject>
#include <QString>
#include <atomic>
#include <memory>

#include "app/workflow/workflow.hpp"

class QThread;

namespace motorlab::ui {

using IdentifySettings = app::workflow::IdentifySettings;
using IdentifyResult = app::workflow::IdentifyOutcome;

struct IdentifyRequest {
  ident::Dataset estimation;
  ident::Dataset validation;  // size() == 0: none
  IdentifySettings settings;
  // Non-empty: after the linear fit, the friction-aware fit and the armature's constants
  // (app::workflow::identifyEstimatorFits) on these recordings, the estimation run first; they
  // go into the result's model, their notes (and why they failed, if they did: the linear fit
  // stands) into frictionNotes.
  QStringList frictionRecordings;
};

class IdentifyWorker : public QObject {
  Q_OBJECT

 public:
  explicit IdentifyWorker(QObject* parent = nullptr);
  ~IdentifyWorker() override;

  // False if a fit is already running.
  bool start(IdentifyRequest request);
  void cancel();
  bool isRunning() const { return m_thread != nullptr; }

  // Valid after finished(true).
  const IdentifyResult& result() const { return *m_result; }
  // What the friction-aware fit of the last request noted (no current columns, ...).
  const QStringList& frictionNotes() const { return m_frictionNotes; }
  // After finished(false): why, and whether it was a cancel.
  QString errorString() const { return m_error; }
  bool wasCancelled() const { return m_cancelled; }

 signals:
  void progress(double fraction, const QString& text);
  void finished(bool ok);

 private:
  QThread* m_thread = nullptr;
  std::atomic<bool> m_cancel{false};
  std::shared_ptr<IdentifyResult> m_result = std::make_shared<IdentifyResult>();
  QString m_error;
  QStringList m_frictionNotes;
  bool m_cancelled = false;
};

}  // namespace motorlab::ui
