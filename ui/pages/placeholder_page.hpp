// A page that is not built yet: says so honestly and what will arrive, no fake controls.
#pragma once

#include <QWidget>

namespace motorlab::ui {

class PlaceholderPage : public QWidget {
  Q_OBJECT

 public:
  PlaceholderPage(const QString& title, const QString& arrives, QWidget* parent = nullptr);
};

}  // namespace motorlab::ui
