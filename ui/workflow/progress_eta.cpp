#include "ui/workflow/progress_eta.hpp"

#include <QCoreApplication>
#include <QProgressBar>
#include <algorithm>
#include <cmath>

namespace motorlab::ui {

namespace {
QString tr(const char* s) {
  return QCoreApplication::translate("ProgressEta", s);
}
}  // namespace

ProgressEta::ProgressEta(QProgressBar* bar) : m_bar(bar) {}

void ProgressEta::start() {
  m_clock.start();
  m_bar->setValue(m_bar->minimum());
  m_bar->setTextVisible(true);
  m_bar->setFormat(tr("%p % · estimating…"));
}

QString ProgressEta::timeLeft(double fraction, qint64 elapsedMs) {
  // Below 2 % or half a second the rate says little yet.
  if (fraction < 0.02 || elapsedMs < 500) return tr("estimating…");
  if (fraction >= 1.0) return tr("finishing");
  const double left = static_cast<double>(elapsedMs) * (1.0 - fraction) / fraction / 1000.0;
  if (left < 1.5) return tr("about 1 s left");
  if (left < 90) return tr("about %1 s left").arg(std::lround(left));
  return tr("about %1 min left").arg(std::lround(left / 60.0));
}

void ProgressEta::update(double fraction, const QString& stage) {
  const double f = std::clamp(fraction, 0.0, 1.0);
  m_bar->setValue(m_bar->minimum() +
                  static_cast<int>(std::lround(f * (m_bar->maximum() - m_bar->minimum()))));
  const qint64 elapsed = m_clock.isValid() ? m_clock.elapsed() : 0;
  QString format = tr("%p % · ") + timeLeft(f, elapsed);
  if (!stage.isEmpty()) format += QStringLiteral(" · ") + stage;
  m_bar->setFormat(format);
}

void ProgressEta::finish(const QString& word, bool full) {
  if (full) m_bar->setValue(m_bar->maximum());
  m_bar->setFormat(tr("%p % · ") + word);
}

}  // namespace motorlab::ui
