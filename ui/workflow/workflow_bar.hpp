// WorkflowBar: the paper's workflow always in view, under the E-STOP bar: Connect → Experiment →
// Identify → Control → Track. Each step says whether it is done (with what was done: "2
// recordings", "order 4, 97.9 %"), the next one is highlighted, and the button goes to the
// next step's page. The main window sets the steps' states from the link and the Workspace;
// the bar only shows them.
//
// objectNames: workflowBar, workflowStep<Name> (e.g. workflowStepIdentify), workflowNextButton.
#pragma once

#include <QString>
#include <QWidget>
#include <array>

class QLabel;
class QPushButton;

namespace motorlab::ui {

class WorkflowBar : public QWidget {
  Q_OBJECT

 public:
  enum Step { kConnect, kExperiment, kIdentify, kControl, kTrack, kStepCount };

  explicit WorkflowBar(QWidget* parent = nullptr);

  // done: the step is complete; detail: what was done, or what is missing.
  void setStep(Step step, bool done, const QString& detail);
  bool isDone(Step step) const { return m_done[step]; }
  // The first step not done (kStepCount when all are).
  Step next() const;
  static QString stepName(Step step);
  // What the next-step button says ("Next: Identify a model").
  QString nextText() const;

 signals:
  void goTo(motorlab::ui::WorkflowBar::Step step);

 private:
  void refresh();

  std::array<QPushButton*, kStepCount> m_steps{};
  std::array<bool, kStepCount> m_done{};
  std::array<QString, kStepCount> m_detail;
  QPushButton* m_next = nullptr;
};

}  // namespace motorlab::ui
