#include "ui/workflow/workflow_bar.hpp"

#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>

namespace motorlab::ui {

namespace {
const char* const kNames[] = {"Connect", "Experiment", "Identify", "Control", "Track"};
const char* const kNextTexts[] = {
    QT_TRANSLATE_NOOP("WorkflowBar", "Next: connect to a device"),
    QT_TRANSLATE_NOOP("WorkflowBar", "Next: record the experiments"),
    QT_TRANSLATE_NOOP("WorkflowBar", "Next: identify a model"),
    QT_TRANSLATE_NOOP("WorkflowBar", "Next: design and upload the MPC"),
    QT_TRANSLATE_NOOP("WorkflowBar", "Next: track a step and a sine"),
};
}  // namespace

WorkflowBar::WorkflowBar(QWidget* parent) : QWidget(parent) {
  setObjectName(QStringLiteral("workflowBar"));
  auto* row = new QHBoxLayout(this);
  row->setContentsMargins(4, 2, 4, 2);
  row->setSpacing(2);
  for (int i = 0; i < kStepCount; ++i) {
    if (i > 0) {
      auto* arrow = new QLabel(QStringLiteral("→"), this);
      arrow->setAlignment(Qt::AlignCenter);
      row->addWidget(arrow);
    }
    auto* b = new QPushButton(tr(kNames[i]), this);
    b->setObjectName(QStringLiteral("workflowStep%1").arg(QLatin1String(kNames[i])));
    b->setFlat(true);
    b->setFocusPolicy(Qt::NoFocus);
    b->setCursor(Qt::PointingHandCursor);
    connect(b, &QPushButton::clicked, this, [this, i] { emit goTo(static_cast<Step>(i)); });
    m_steps[static_cast<std::size_t>(i)] = b;
    row->addWidget(b);
  }
  row->addStretch(1);
  m_next = new QPushButton(this);
  m_next->setObjectName(QStringLiteral("workflowNextButton"));
  m_next->setFocusPolicy(Qt::NoFocus);
  connect(m_next, &QPushButton::clicked, this, [this] {
    if (next() != kStepCount) emit goTo(next());
  });
  row->addWidget(m_next);
  refresh();
}

QString WorkflowBar::stepName(Step step) {
  return tr(kNames[step]);
}

void WorkflowBar::setStep(Step step, bool done, const QString& detail) {
  if (m_done[step] == done && m_detail[step] == detail) return;
  m_done[step] = done;
  m_detail[step] = detail;
  refresh();
}

WorkflowBar::Step WorkflowBar::next() const {
  for (int i = 0; i < kStepCount; ++i)
    if (!m_done[static_cast<std::size_t>(i)]) return static_cast<Step>(i);
  return kStepCount;
}

QString WorkflowBar::nextText() const {
  const Step n = next();
  return n == kStepCount ? tr("All steps done: Track again or tune on the Control page")
                         : tr(kNextTexts[n]);
}

void WorkflowBar::refresh() {
  const Step n = next();
  for (int i = 0; i < kStepCount; ++i) {
    QPushButton* b = m_steps[static_cast<std::size_t>(i)];
    const bool isDone = m_done[static_cast<std::size_t>(i)];
    const QString& detail = m_detail[static_cast<std::size_t>(i)];
    QString text = (isDone ? QStringLiteral("✓ ") : QString()) + stepName(static_cast<Step>(i));
    if (!detail.isEmpty()) text += QStringLiteral(" (%1)").arg(detail);
    b->setText(text);
    b->setToolTip(isDone ? tr("Done: %1. Click to go to the page.").arg(detail)
                         : tr("To do%1. Click to go to the page.")
                               .arg(detail.isEmpty() ? QString() : QStringLiteral(": ") + detail));
    // The next step stands out.
    QFont f = b->font();
    f.setBold(i == n);
    b->setFont(f);
    b->setStyleSheet(i == n ? QStringLiteral("QPushButton { color: palette(highlight); }")
                            : QString());
  }
  m_next->setText(nextText() + (n == kStepCount ? QString() : QStringLiteral("  →")));
  m_next->setVisible(n != kStepCount);
}

}  // namespace motorlab::ui
