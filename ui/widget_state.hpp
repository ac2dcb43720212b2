// Disabled controls say why. enableFor() enables a widget, or disables it with the reason in its
// tooltip and status tip (the main window's status line shows it on hover): "Unavailable: no
// device connected (Connect page)". The tooltip it has while enabled comes back when it is
// enabled again. disabledReason() is the reason last given (empty while enabled).
#pragma once

#include <QString>

class QWidget;

namespace motorlab::ui {

void enableFor(QWidget* widget, const QString& whyNot);
QString disabledReason(const QWidget* widget);

}  // namespace motorlab::ui
