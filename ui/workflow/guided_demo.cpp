#include "ui/workflow/guided_demo.hpp"

#include <QTimer>

#include "app/link/device_link.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/main_window.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/identify_page.hpp"
#include "ui/pages/track_page.hpp"

namespace motorlab::ui {

namespace {
constexpr unsigned kEstimationSeed = 11;
constexpr unsigned kValidationSeed = 12;
constexpr int kTimeoutMs = 15 * 60 * 1000;
}  // namespace

GuidedDemo::GuidedDemo(MainWindow& window, QObject* parent) : QObject(parent), m_window(window) {}

void GuidedDemo::start(double experimentSeconds, int pauseMs) {
  m_seconds = experimentSeconds;
  m_pauseMs = pauseMs;
  // Two experiments at any simulation speed, a fit and a 10 s run: far below this, unless a
  // device stopped answering.
  QTimer::singleShot(kTimeoutMs, this, [this] { fail(tr("no progress for %1 min").arg(kTimeoutMs / 60000)); });
  app::DeviceLink* link = m_window.links().link();
  if (link == nullptr) return fail(tr("no device connected"));
  if (link->hasDeviceInfo()) return runExperiment(kEstimationSeed);
  m_pending = connect(link, &app::DeviceLink::helloReceived, this,
                      [this] { runExperiment(kEstimationSeed); }, Qt::SingleShotConnection);
}

void GuidedDemo::after(void (GuidedDemo::*next)()) {
  QTimer::singleShot(m_pauseMs, this, [this, next] {
    if (!m_done) (this->*next)();
  });
}

void GuidedDemo::runExperiment(unsigned seed) {
  m_window.showPage(m_window.experimentPage());
  ExperimentPage* page = m_window.experimentPage();
  protocol::StartExcitation ex = page->excitation();
  ex.seed = seed;
  ex.duration = static_cast<float>(m_seconds);
  page->setExcitation(ex);
  m_window.log(tr("demo: experiment, seed %1").arg(seed));
  m_pending = connect(page, &ExperimentPage::experimentFinished, this,
          [this, seed](const app::RunOutcome& o) {
            onExperimentDone(seed, o.status == app::RunOutcome::Status::kCompleted, o.message, o.path);
          },
          Qt::SingleShotConnection);
  QString error;
  if (!page->startExperiment(&error)) fail(tr("experiment: %1").arg(error));
}

void GuidedDemo::onExperimentDone(unsigned seed, bool ok, const QString& message,
                                  const QString& path) {
  if (!ok) return fail(tr("experiment: %1").arg(message));
  if (seed == kEstimationSeed) {
    m_estimation = path;
    QTimer::singleShot(m_pauseMs, this, [this] {
      if (!m_done) runExperiment(kValidationSeed);
    });
    return;
  }
  m_validation = path;
  after(&GuidedDemo::fit);
}

void GuidedDemo::fit() {
  m_window.showPage(m_window.identifyPage());
  IdentifyPage* page = m_window.identifyPage();
  QString error;
  if (!page->setEstimationData(m_estimation, &error) ||
      !page->setValidationData(m_validation, &error)) {
    return fail(tr("identify: %1").arg(error));
  }
  m_window.log(tr("demo: fitting the model"));
  m_pending = connect(page, &IdentifyPage::fitFinished, this,
          [this, page](bool ok) {
            QString why;
            if (!ok) return fail(tr("identify: %1").arg(page->statusText()));
            if (page->acceptModel(&why).isEmpty()) return fail(tr("identify: %1").arg(why));
            after(&GuidedDemo::design);
          },
          Qt::SingleShotConnection);
  if (!page->startFit(&error)) fail(tr("identify: %1").arg(error));
}

void GuidedDemo::design() {
  m_window.showPage(m_window.controlPage());
  ControlPage* page = m_window.controlPage();
  m_window.log(tr("demo: designing the Table 1 MPC and previewing it"));
  const auto previewed = [this] { after(&GuidedDemo::upload); };
  if (page->previewCurrent()) return previewed();
  m_pending = connect(page, &ControlPage::previewReady, this,
                      [this, previewed](bool ok) {
                        if (!ok) return fail(tr("control: %1").arg(m_window.controlPage()->statusText()));
                        previewed();
                      },
                      Qt::SingleShotConnection);
  QString error;
  if (!page->design(&error)) fail(tr("control: %1").arg(error));
}

void GuidedDemo::upload() {
  ControlPage* page = m_window.controlPage();
  m_window.log(tr("demo: uploading the design"));
  m_pending = connect(page, &ControlPage::deviceAnswered, this,
          [this](bool accepted, const QString& message) {
            if (!accepted) return fail(tr("control: %1").arg(message));
            QTimer::singleShot(m_pauseMs, this, [this] {
              if (!m_done) track(false);
            });
          },
          Qt::SingleShotConnection);
  QString error;
  if (!page->upload(&error)) fail(tr("control: %1").arg(error));
}

void GuidedDemo::track(bool sine) {
  m_window.showPage(m_window.trackPage());
  TrackPage* page = m_window.trackPage();
  page->setReference(sine ? TrackPage::Reference::kSine : TrackPage::Reference::kStep);
  page->setAmplitude(2.0);
  page->setPeriod(10.0);
  page->setDuration(sine ? 20.0 : 10.0);
  m_window.log(sine ? tr("demo: tracking a 2 m, 10 s sine") : tr("demo: tracking a 2 m step"));
  m_pending = connect(page, &TrackPage::trackingFinished, this,
          [this, sine](const app::RunOutcome& o) {
            if (o.status != app::RunOutcome::Status::kCompleted) return fail(tr("track: %1").arg(o.message));
            if (!sine) {
              QTimer::singleShot(m_pauseMs, this, [this] {
                if (!m_done) track(true);
              });
              return;
            }
            m_window.log(tr("demo: done"));
            m_done = true;
            emit finished(true, QString());
          },
          Qt::SingleShotConnection);
  QString error;
  if (!page->startTracking(&error)) fail(tr("track: %1").arg(error));
}

void GuidedDemo::fail(const QString& message) {
  // A step that failed at once leaves its wait connected: it must not resume the demo later.
  disconnect(m_pending);
  if (m_done) return;
  m_done = true;
  m_window.log(tr("demo stopped: %1").arg(message));
  emit finished(false, message);
}

}  // namespace motorlab::ui
