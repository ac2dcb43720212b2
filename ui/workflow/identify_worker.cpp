#include "ui/workflow/identify_worker.hpp"

#include <QThread>

#include "app/workflow/estimator_fits.hpp"

namespace motorlab::ui {

IdentifyWorker::IdentifyWorker(QObject* parent) : QObject(parent) {}

IdentifyWorker::~IdentifyWorker() {
  if (m_thread != nullptr) {
    m_cancel = true;
    m_thread->wait();
    delete m_thread;
  }
}

bool IdentifyWorker::start(IdentifyRequest request) {
  if (m_thread != nullptr) return false;
  m_cancel = false;
  m_cancelled = false;
  m_error.clear();
  auto req = std::make_shared<const IdentifyRequest>(std::move(request));
  auto pending = std::make_shared<IdentifyResult>();
  auto error = std::make_shared<QString>();
  auto ok = std::make_shared<bool>(false);
  auto notes = std::make_shared<QStringList>();
  // `this` outlives the thread: the destructor waits for it.
  m_thread = QThread::create([this, req, pending, error, ok, notes] {
    const auto post = [this](double f, const QString& t) {
      QMetaObject::invokeMethod(
          this, [this, f, t] { emit progress(f, t); }, Qt::QueuedConnection);
    };
    // With a friction-aware fit to follow, the linear fit is the first 80 % of the bar.
    const double share = req->frictionRecordings.isEmpty() ? 1.0 : 0.8;
    app::workflow::Step s = app::workflow::identify(
        req->estimation, req->validation, req->settings, *pending,
        [&](double f, const QString& t) { post(share * f, t); }, &m_cancel);
    // A friction-aware fit that fails leaves the linear fit good, with the reason in the notes.
    if (s.ok() && !req->frictionRecordings.isEmpty() && !m_cancel) {
      const app::workflow::Step f = app::workflow::identifyEstimatorFits(
          req->frictionRecordings, pending->model, [&](const QString& t) { post(0.85, t); },
          notes.get());
      if (!f.ok()) *notes << f.message;
    }
    *ok = s.ok();
    *error = s.message;
  });
  // Queued to this thread, after every progress event the fit posted.
  connect(m_thread, &QThread::finished, this, [this, pending, error, ok, notes] {
    m_thread->deleteLater();
    m_thread = nullptr;
    m_frictionNotes = *notes;
    if (*ok) {
      m_result = pending;
    } else {
      m_error = *error;
      m_cancelled = m_cancel.load();
    }
    emit finished(*ok);
  });
  m_thread->start();
  return true;
}

void IdentifyWorker::cancel() {
  if (m_thread != nullptr) m_cancel = true;
}

}  // namespace motorlab::ui
