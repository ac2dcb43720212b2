#include "ui/pages/placeholder_page.hpp"

#include <QLabel>
#include <QVBoxLayout>

namespace motorlab::ui {

PlaceholderPage::PlaceholderPage(const QString& title, const QString& arrives, QWidget* parent)
    : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  auto* heading = new QLabel(QStringLiteral("<h2>%1</h2>").arg(title.toHtmlEscaped()), this);
  auto* text = new QLabel(tr("Arrives with issue 6: %1").arg(arrives), this);
  text->setObjectName(QStringLiteral("placeholderText"));
  text->setWordWrap(true);
  layout->addWidget(heading);
  layout->addWidget(text);
  layout->addStretch(1);
}

}  // namespace motorlab::ui
