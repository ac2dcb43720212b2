// Which column of a CSV recording is time, an input, an output or ignored: the Identify page's
// answer to a file without a '# roles:' line (EMPS's, a logger's export), whose guessed columns
// it says in red. One role box per column, preset to what the page read; OK only with one time
// column, at least one input and at least one output, and a line that says what is missing.
//
// Widgets by objectName: roleCombo_<column index>, columnsProblemLabel.
#pragma once

#include <QDialog>
#include <QStringList>
#include <QVector>

class QComboBox;
class QDialogButtonBox;
class QLabel;

namespace motorlab::ui {

class ColumnRolesDialog : public QDialog {
  Q_OBJECT
 public:
  enum Role { kTime, kInput, kOutput, kIgnore };
  // columns: the file's column names; the preset names which of them are which (the rest
  // start as ignored).
  ColumnRolesDialog(const QString& file, const QStringList& columns, const QString& time,
                    const QStringList& inputs, const QStringList& outputs,
                    QWidget* parent = nullptr);

  void setRole(int column, Role role);
  // What OK stands for; empty when the choice is incomplete.
  QString timeColumn() const;
  QStringList inputColumns() const;
  QStringList outputColumns() const;
  // Empty when OK can be pressed, else what is missing.
  QString problem() const;

 private:
  QStringList columnsWith(Role role) const;
  void check();

  QStringList m_columns;
  QVector<QComboBox*> m_roles;
  QLabel* m_problem = nullptr;
  QDialogButtonBox* m_buttons = nullptr;
};

}  // namespace motorlab::ui
