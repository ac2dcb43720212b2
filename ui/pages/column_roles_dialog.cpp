#include "ui/pages/column_roles_dialog.hpp"

#include <QComboBox>
#include <QDialogButtonBox>
#include <QFormLayout>
#include <QLabel>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QVBoxLayout>

#include "ui/scope/plot_palette.hpp"

namespace motorlab::ui {

ColumnRolesDialog::ColumnRolesDialog(const QString& file, const QStringList& columns,
                                     const QString& time, const QStringList& inputs,
                                     const QStringList& outputs, QWidget* parent)
    : QDialog(parent), m_columns(columns) {
  setWindowTitle(tr("Columns of %1").arg(file));
  auto* outer = new QVBoxLayout(this);
  auto* intro = new QLabel(tr("Which column is the time, which are the inputs and which the "
                              "outputs of the model; the rest are ignored."),
                           this);
  intro->setWordWrap(true);
  outer->addWidget(intro);

  // A logger may write dozens of columns: beyond a dozen the list scrolls, the buttons stay in
  // view.
  constexpr int kRowsInView = 12;
  auto* list = new QWidget(this);
  auto* form = new QFormLayout(list);
  form->setContentsMargins(0, 0, 0, 0);
  for (int i = 0; i < columns.size(); ++i) {
    auto* role = new QComboBox(list);
    role->setObjectName(QStringLiteral("roleCombo_%1").arg(i));
    role->addItem(tr("time"), kTime);
    role->addItem(tr("input"), kInput);
    role->addItem(tr("output"), kOutput);
    role->addItem(tr("ignore"), kIgnore);
    const QString& name = columns[i];
    role->setCurrentIndex(name == time             ? kTime
                          : inputs.contains(name)  ? kInput
                          : outputs.contains(name) ? kOutput
                                                   : kIgnore);
    connect(role, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] { check(); });
    form->addRow(name, role);
    m_roles << role;
  }
  if (columns.size() <= kRowsInView) {
    outer->addWidget(list);
  } else {
    auto* scroll = new QScrollArea(this);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
    const QSize all = list->sizeHint();
    scroll->setWidget(list);
    scroll->setMinimumSize(all.width() + scroll->verticalScrollBar()->sizeHint().width(),
                           all.height() * kRowsInView / static_cast<int>(columns.size()));
    outer->addWidget(scroll, 1);
  }

  m_problem = new QLabel(this);
  m_problem->setObjectName(QStringLiteral("columnsProblemLabel"));
  m_problem->setWordWrap(true);
  QPalette pal = m_problem->palette();
  pal.setColor(QPalette::WindowText, series::kVermillion);
  m_problem->setPalette(pal);
  outer->addWidget(m_problem);

  m_buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, this);
  connect(m_buttons, &QDialogButtonBox::accepted, this, &QDialog::accept);
  connect(m_buttons, &QDialogButtonBox::rejected, this, &QDialog::reject);
  outer->addWidget(m_buttons);
  check();
}

void ColumnRolesDialog::setRole(int column, Role role) {
  if (column >= 0 && column < m_roles.size()) m_roles[column]->setCurrentIndex(role);
}

QStringList ColumnRolesDialog::columnsWith(Role role) const {
  QStringList names;
  for (int i = 0; i < m_roles.size(); ++i)
    if (m_roles[i]->currentData().toInt() == role) names << m_columns[i];
  return names;
}

QString ColumnRolesDialog::timeColumn() const {
  const QStringList t = columnsWith(kTime);
  return problem().isEmpty() ? t.front() : QString();
}
QStringList ColumnRolesDialog::inputColumns() const {
  return problem().isEmpty() ? columnsWith(kInput) : QStringList();
}
QStringList ColumnRolesDialog::outputColumns() const {
  return problem().isEmpty() ? columnsWith(kOutput) : QStringList();
}

QString ColumnRolesDialog::problem() const {
  const int times = static_cast<int>(columnsWith(kTime).size());
  if (times != 1)
    return times == 0 ? tr("Choose the time column.")
                      : tr("One time column only (%1 are chosen).").arg(times);
  if (columnsWith(kInput).isEmpty()) return tr("Choose at least one input.");
  if (columnsWith(kOutput).isEmpty()) return tr("Choose at least one output.");
  return {};
}

void ColumnRolesDialog::check() {
  const QString p = problem();
  m_problem->setText(p);
  m_problem->setVisible(!p.isEmpty());
  m_buttons->button(QDialogButtonBox::Ok)->setEnabled(p.isEmpty());
}

}  // namespace motorlab::ui
