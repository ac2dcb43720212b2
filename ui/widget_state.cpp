#include "ui/widget_state.hpp"

#include <QCoreApplication>
#include <QVariant>
#include <QWidget>

namespace motorlab::ui {

namespace {
constexpr const char* kEnabledTip = "motorlabEnabledToolTip";
constexpr const char* kReason = "motorlabDisabledReason";
}  // namespace

void enableFor(QWidget* w, const QString& whyNot) {
  if (!w->property(kEnabledTip).isValid()) w->setProperty(kEnabledTip, w->toolTip());
  const QString tip = w->property(kEnabledTip).toString();
  w->setProperty(kReason, whyNot);
  w->setEnabled(whyNot.isEmpty());
  if (whyNot.isEmpty()) {
    w->setToolTip(tip);
    w->setStatusTip(QString());
    return;
  }
  const QString unavailable = QCoreApplication::translate("motorlab", "Unavailable: %1").arg(whyNot);
  w->setToolTip(tip.isEmpty() ? unavailable : QStringLiteral("%1\n\n%2").arg(tip, unavailable));
  w->setStatusTip(unavailable);
}

QString disabledReason(const QWidget* w) {
  return w->isEnabled() ? QString() : w->property(kReason).toString();
}

}  // namespace motorlab::ui
