// The main window at 1280 x 800 (the smallest screen the GUI is made for) on the simulated
// device: after each page's main action (connect, a short experiment, the paper model, a design
// and its upload, a short step, tool detection) the page's outcome label and primary buttons lie
// inside the visible part of the page without scrolling, and none is squeezed below its own
// minimum size (a clipped button or a wrapped label cut off); no page scrolls sideways.
#include <QAbstractScrollArea>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QPushButton>
#include <QScrollBar>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include "app/link/sim_link.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/main_window.hpp"
#include "ui/pages/control_page.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/firmware_page.hpp"
#include "ui/pages/track_page.hpp"
#include "ui/workflow/workspace.hpp"
#include "ui_test_util.hpp"

using motorlab::ui::MainWindow;
using motorlab::test::find;

class TestLayout : public QObject {
  Q_OBJECT

  QTemporaryDir m_dir;

  // Empty when `name` is shown whole without scrolling: visible, inside every scroll area's
  // viewport it lies in (scrolled to the top), inside the window, and not below its minimum
  // size; otherwise what is wrong.
  static QString notInView(MainWindow& w, const char* name) {
    auto* widget = w.findChild<QWidget*>(QString::fromLatin1(name));
    if (widget == nullptr) return QStringLiteral("%1: no such widget").arg(name);
    if (!widget->isVisible()) return QStringLiteral("%1: not visible").arg(name);
    const QRect inWindow(widget->mapTo(&w, QPoint(0, 0)), widget->size());
    if (!w.rect().contains(inWindow))
      return QStringLiteral("%1: %2 outside the window %3")
          .arg(name, rectText(inWindow), rectText(w.rect()));
    for (QWidget* p = widget->parentWidget(); p != nullptr; p = p->parentWidget()) {
      auto* scroll = qobject_cast<QAbstractScrollArea*>(p);
      if (scroll == nullptr || !scroll->viewport()->isAncestorOf(widget)) continue;
      const QRect inViewport(widget->mapTo(scroll->viewport(), QPoint(0, 0)), widget->size());
      const int scrolled = scroll->verticalScrollBar()->value();
      if (!scroll->viewport()->rect().contains(inViewport.translated(0, scrolled)))
        return QStringLiteral("%1: %2 beyond the visible %3 of %4 (scroll to see it)")
            .arg(name, rectText(inViewport.translated(0, scrolled)),
                 rectText(scroll->viewport()->rect()), scroll->objectName());
    }
    const QSize min = widget->minimumSizeHint();
    if (widget->width() < min.width() || widget->height() < min.height())
      return QStringLiteral("%1: %2x%3 below its minimum %4x%5 (clipped)")
          .arg(name)
          .arg(widget->width())
          .arg(widget->height())
          .arg(min.width())
          .arg(min.height());
    if (auto* label = qobject_cast<QLabel*>(widget);
        label != nullptr && label->wordWrap() && label->height() < label->heightForWidth(label->width()))
      return QStringLiteral("%1: its text needs %2 px, it has %3 (cut off)")
          .arg(name)
          .arg(label->heightForWidth(label->width()))
          .arg(label->height());
    return {};
  }

  static QString rectText(const QRect& r) {
    return QStringLiteral("[%1,%2 %3x%4]").arg(r.x()).arg(r.y()).arg(r.width()).arg(r.height());
  }

  // Shows page `index` and checks every named widget on it.
  static void checkPage(MainWindow& w, int index, std::initializer_list<const char*> names) {
    w.showPage(index);
    QTest::qWait(50);  // the layouts settle
    QStringList wrong;
    // No page is wider than the window has room for: its right edge would be cut off.
    for (auto* scroll : w.findChildren<QAbstractScrollArea*>(QString(), Qt::FindChildrenRecursively)) {
      if (scroll->isVisible() && scroll->objectName().endsWith(QLatin1String("PageScroll")) &&
          scroll->horizontalScrollBar()->maximum() > 0)
        wrong << QStringLiteral("%1 scrolls %2 px sideways").arg(scroll->objectName()).arg(scroll->horizontalScrollBar()->maximum());
    }
    for (const char* n : names)
      if (const QString why = notInView(w, n); !why.isEmpty()) wrong << why;
    QVERIFY2(wrong.isEmpty(), qPrintable(QStringLiteral("page %1: ").arg(index) +
                                         wrong.join(QStringLiteral("; "))));
  }

 private slots:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);
    QVERIFY(m_dir.isValid());
    qputenv("MOTORLAB_SESSION_ROOT", m_dir.filePath(QStringLiteral("sessions")).toUtf8());
  }

  void outcomesAndPrimaryButtonsAreInViewAt1280x800() {
    MainWindow w;
    w.resize(1280, 800);
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    QTest::qWait(50);
    QCOMPARE(w.size(), QSize(1280, 800));  // the window fits the screen: nothing forces it wider
    QString error;
    QVERIFY2(w.workspace().createSession(m_dir.filePath(QStringLiteral("layout")),
                                         QStringLiteral("layout"), error),
             qPrintable(error));

    // Connect: the simulated device, 10 times real time (slow enough that a loaded machine does
    // not starve the link while the window paints).
    QVERIFY(motorlab::test::connectSim(w.links(), 10.0));
    // As the operator sees it a few seconds on: the device's own link counters (whose frame
    // count only grows) shown at three digits.
    QTRY_VERIFY_WITH_TIMEOUT(w.links().link()->hasDeviceCounters() &&
                                 w.links().link()->deviceCounters().frames >= 200,
                             5000);
    QTest::qWait(600);  // the page's next health update shows them
    checkPage(w, 0, {"deviceCombo", "connectButton", "limitsStatus"});
    if (QTest::currentTestFailed()) return;

    // Monitor: the four live scopes.
    checkPage(w, 1, {"dutyScope", "positionScope", "speedScope", "solverScope"});
    if (QTest::currentTestFailed()) return;

    // Experiment: a 5 s random PWM run to its end.
    auto* experiment = w.experimentPage();
    find<QDoubleSpinBox>(*experiment, "durationSpin")->setValue(5.0);
    QSignalSpy recorded(experiment, &motorlab::ui::ExperimentPage::experimentFinished);
    QVERIFY2(experiment->startExperiment(&error), qPrintable(error));
    QVERIFY(recorded.wait(20000));
    checkPage(w, 2, {"presetCombo", "runButton", "abortButton", "runProgress", "statusLabel",
                     "experimentSpeedScope"});
    if (QTest::currentTestFailed()) return;

    // Identify: the paper's model in use.
    w.showPage(3);
    QTest::mouseClick(find<QPushButton>(w, "paperButton"), Qt::LeftButton);
    QTRY_VERIFY_WITH_TIMEOUT(w.workspace().model() != nullptr, 2000);
    checkPage(w, 3, {"fitButton", "fitStatus", "acceptButton", "modelLabel", "fitTable",
                     "frictionLabel", "frictionCheck", "frictionMapCombo", "deadBandCombo"});
    if (QTest::currentTestFailed()) return;

    // Control: the Table 1 design previewed and uploaded.
    auto* control = w.controlPage();
    w.showPage(4);
    QVERIFY2(control->design(&error), qPrintable(error));
    QTRY_VERIFY_WITH_TIMEOUT(control->previewCurrent(), 30000);
    QSignalSpy answered(control, &motorlab::ui::ControlPage::deviceAnswered);
    QVERIFY2(control->upload(&error), qPrintable(error));
    QVERIFY(answered.wait(5000));
    QTRY_VERIFY_WITH_TIMEOUT(!control->deviceCheck().isEmpty(), 2000);
    checkPage(w, 4, {"uploadButton", "applyButton", "revertButton", "undoButton",
                     "controlStatus", "runningLabel", "deviceCheckLabel", "comparisonTable",
                     "gainsLabel", "stepPlot", "positionLimitsCheck"});
    if (QTest::currentTestFailed()) return;

    // Track: a 3 s step to its end (whatever it lands at: the layout is what is tested).
    auto* track = w.trackPage();
    track->setDuration(3.0);
    QSignalSpy tracked(track, &motorlab::ui::TrackPage::trackingFinished);
    QVERIFY2(track->startTracking(&error), qPrintable(error));
    QVERIFY(tracked.wait(20000));
    checkPage(w, 5,
              {"startButton", "stopButton", "trackProgress", "trackStatus", "metricsLabel",
               "trackEstimatorCombo", "trackDeadBandSpin", "trackFrictionPositiveSpin",
               "trackFrictionNegativeSpin", "trackResistanceSpin", "trackInductanceSpin",
               "trackBackEmfSpin", "trackPositionScope"});
    if (QTest::currentTestFailed()) return;

    // Firmware: the tools detected.
    auto* firmware = w.firmwarePage();
    firmware->detectTools();
    QTRY_VERIFY_WITH_TIMEOUT(!firmware->isDetecting(), 10000);
    checkPage(w, 6, {"detectToolsButton", "detectStatus", "flashButton", "flashStatus",
                     "linkNotice"});
    if (QTest::currentTestFailed()) return;

    // The E-STOP is always in view.
    QVERIFY2(notInView(w, "estopButton").isEmpty(), qPrintable(notInView(w, "estopButton")));
  }
};

QTEST_MAIN(TestLayout)
#include "test_layout.moc"
