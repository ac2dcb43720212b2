// The Control page's background work, off the GUI thread so that editing never waits on it:
//
// - PreviewWorker: app::workflow::previewDesign for the settings being edited. One preview runs
//   at a time; a request that arrives meanwhile waits, and a newer one replaces it (only the
//   latest edit is worth previewing). Each result carries the request's id.
// - TuneWorker: app::workflow::tuneToSpec with progress and cancel.
//
// Threading as IdentifyWorker: construct, request, cancel and read results from the GUI thread;
// the signals arrive there. The destructors cancel what runs and wait for it.
#pragma once

#include <QObject>
#include <QString>
#include <atomic>
#include <memory>
#include <optional>

#include "app/workflow/design_preview.hpp"
#include "app/workflow/tune_to_spec.hpp"

class QThread;

namespace motorlab::ui {

struct PreviewRequest {
  int id = 0;
  model::StateSpaceXd discrete;  // at the device's control period
  protocol::SetMpc mpc;
  protocol::SetEstimator estimator;
  app::workflow::PreviewOptions options;
};

class PreviewWorker : public QObject {
  Q_OBJECT

 public:
  explicit PreviewWorker(QObject* parent = nullptr);
  ~PreviewWorker() override;

  void request(PreviewRequest request);
  bool isBusy() const { return m_thread != nullptr || m_pending.has_value(); }

  // The last finished preview (valid after finished(id, true)), or why it failed.
  std::shared_ptr<const app::workflow::DesignPreview> result() const { return m_result; }
  QString errorString() const { return m_error; }

 signals:
  void finished(int id, bool ok);

 private:
  void startNext();

  QThread* m_thread = nullptr;
  std::optional<PreviewRequest> m_pending;
  std::atomic<bool> m_cancel{false};
  std::shared_ptr<const app::workflow::DesignPreview> m_result;
  QString m_error;
};

struct TuneRequest {
  model::StateSpaceXd discrete;
  protocol::SetMpc base;
  protocol::SetEstimator estimator;
  app::workflow::TuneSpec spec;
  app::workflow::TuneSpace space;
};

class TuneWorker : public QObject {
  Q_OBJECT

 public:
  explicit TuneWorker(QObject* parent = nullptr);
  ~TuneWorker() override;

  // False if a search is already running.
  bool start(TuneRequest request);
  void cancel();
  bool isRunning() const { return m_thread != nullptr; }

  // Valid after finished(true).
  const app::workflow::TuneResult& result() const { return *m_result; }
  QString errorString() const { return m_error; }
  bool wasCancelled() const { return m_cancelled; }

 signals:
  void progress(double fraction, const QString& text);
  void finished(bool ok);

 private:
  QThread* m_thread = nullptr;
  std::atomic<bool> m_cancel{false};
  std::shared_ptr<app::workflow::TuneResult> m_result =
      std::make_shared<app::workflow::TuneResult>();
  QString m_error;
  bool m_cancelled = false;
};

}  // namespace motorlab::ui
