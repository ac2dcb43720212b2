// Light and dark palettes on the Fusion style (readable in both; the scopes follow the
// palette's Base and Text colours).
#pragma once

#include <QString>

namespace motorlab::ui {

enum class Theme { System, Light, Dark };

Theme themeFromString(const QString& name);  // "light", "dark", anything else: System
QString themeToString(Theme theme);
void applyTheme(Theme theme);  // to the whole QApplication

}  // namespace motorlab::ui
