#include "ui/workflow/design_worker.hpp"

#include <QThread>

namespace motorlab::ui {

namespace wf = app::workflow;

PreviewWorker::PreviewWorker(QObject* parent) : QObject(parent) {}

PreviewWorker::~PreviewWorker() {
  m_pending.reset();
  if (m_thread != nullptr) {
    m_cancel = true;
    m_thread->wait();
    delete m_thread;
  }
}

void PreviewWorker::request(PreviewRequest request) {
  m_pending = std::move(request);
  if (m_thread == nullptr) {
    startNext();
  } else {
    m_cancel = true;  // the running preview is out of date: end it early
  }
}

void PreviewWorker::startNext() {
  if (!m_pending) return;
  auto req = std::make_shared<const PreviewRequest>(std::move(*m_pending));
  m_pending.reset();
  m_cancel = false;
  auto out = std::make_shared<wf::DesignPreview>();
  auto status = std::make_shared<wf::Step>();
  // `this` outlives the thread: the destructor waits for it.
  m_thread = QThread::create([this, req, out, status] {
    *status = wf::previewDesign(req->discrete, req->mpc, req->estimator, req->options, *out,
                                &m_cancel);
  });
  connect(m_thread, &QThread::finished, this, [this, req, out, status] {
    m_thread->deleteLater();
    m_thread = nullptr;
    if (status->ok()) {
      m_result = out;
      m_error.clear();
    } else {
      m_error = status->message;
    }
    // A newer request first: this result is already out of date.
    if (m_pending) {
      startNext();
      return;
    }
    emit finished(req->id, status->ok());
  });
  m_thread->start();
}

TuneWorker::TuneWorker(QObject* parent) : QObject(parent) {}

TuneWorker::~TuneWorker() {
  if (m_thread != nullptr) {
    m_cancel = true;
    m_thread->wait();
    delete m_thread;
  }
}

bool TuneWorker::start(TuneRequest request) {
  if (m_thread != nullptr) return false;
  m_cancel = false;
  m_cancelled = false;
  m_error.clear();
  auto req = std::make_shared<const TuneRequest>(std::move(request));
  auto pending = std::make_shared<wf::TuneResult>();
  auto status = std::make_shared<wf::Step>();
  m_thread = QThread::create([this, req, pending, status] {
    *status = wf::tuneToSpec(
        req->discrete, req->base, req->estimator, req->spec, req->space, *pending,
        [this](double f, const QString& t) {
          QMetaObject::invokeMethod(
              this, [this, f, t] { emit progress(f, t); }, Qt::QueuedConnection);
        },
        &m_cancel);
  });
  connect(m_thread, &QThread::finished, this, [this, pending, status] {
    m_thread->deleteLater();
    m_thread = nullptr;
    if (status->ok()) {
      m_result = pending;
    } else {
      m_error = status->message;
      m_cancelled = m_cancel.load();
    }
    emit finished(status->ok());
  });
  m_thread->start();
  return true;
}

void TuneWorker::cancel() {
  if (m_thread != nullptr) m_cancel = true;
}

}  // namespace motorlab::ui
