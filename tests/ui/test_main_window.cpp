// The main window offscreen on the simulated device, driven through its widgets (found by
// objectName): connect on the Connect page, telemetry reaches the four scopes, E-STOP stops
// the motor, link loss is in the status bar within 1 s, the connection choice persists.
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileInfo>
#include <QLabel>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTest>

#include "app/link/qemu_link.hpp"
#include "app/link/sim_link.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/main_window.hpp"
#include "ui/pages/monitor_panel.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui_test_util.hpp"

using motorlab::app::DeviceLink;
using motorlab::ui::MainWindow;
using motorlab::ui::ScopeWidget;
namespace proto = motorlab::protocol;
using motorlab::test::find;


class TestMainWindow : public QObject {
  Q_OBJECT

 private:
  // Connects to the simulated device at the given speed through the Connect page's widgets.
  static bool connectSim(MainWindow& w, double speed) {
    auto* device = find<QComboBox>(w, "deviceCombo");
    auto* spin = find<QDoubleSpinBox>(w, "simSpeedSpin");
    auto* button = find<QPushButton>(w, "connectButton");
    if (!device || !spin || !button) return false;
    device->setCurrentIndex(device->findData(QStringLiteral("sim")));
    spin->setValue(speed);
    QTest::mouseClick(button, Qt::LeftButton);
    return w.links().simLink() != nullptr;
  }

 private slots:
  void initTestCase() {
    QStandardPaths::setTestModeEnabled(true);  // QSettings go to a test location
    QSettings().clear();
  }

  void pagesAreListedAndQemuSaysWhatItNeeds() {
    MainWindow w;
    QCOMPARE(w.pageNames(), (QStringList{"Connect", "Monitor", "Experiment", "Identify", "Control",
                                         "Track", "Firmware"}));
    for (const char* name : {"connectPage", "monitorPage", "experimentPage", "identifyPage",
                             "controlPage", "trackPage", "firmwarePage"}) {
      QVERIFY2(w.findChild<QWidget*>(QString::fromLatin1(name)), name);
    }
    // QEMU can be chosen when qemu-system-arm and the image are there; otherwise it says why.
    auto* device = find<QComboBox>(w, "deviceCombo");
    const int qemu = device->findData(QStringLiteral("qemu"));
    QVERIFY(qemu >= 0);
    const bool runnable =
        !QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty() &&
        QFileInfo::exists(motorlab::app::QemuLink::defaultImagePath());
    const bool enabled =
        device->model()->flags(device->model()->index(qemu, 0)).testFlag(Qt::ItemIsEnabled);
    QCOMPARE(enabled, runnable);
    if (!runnable) {
      const QString tip = device->itemData(qemu, Qt::ToolTipRole).toString();
      QVERIFY2(tip.contains(QStringLiteral("not found on PATH")) ||
                   tip.contains(QStringLiteral("is not there")),
               qPrintable(tip));
    }
    QCOMPARE(device->currentData().toString(), QStringLiteral("sim"));  // the default
  }

  void connectShowsDeviceInfoAndTelemetryReachesTheScopes() {
    MainWindow w;
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    w.showPage(1);  // Monitor, so the scopes redraw
    QVERIFY(connectSim(w, 10.0));
    auto* button = find<QPushButton>(w, "connectButton");
    QCOMPARE(button->text(), QStringLiteral("Disconnect"));
    QTRY_VERIFY_WITH_TIMEOUT(
        find<QLabel>(w, "infoBoard")->text().contains(QStringLiteral("simulated")), 3000);
    QVERIFY(find<QLabel>(w, "statusFirmware")->text().startsWith(QStringLiteral("firmware ")));
    QVERIFY(find<QLabel>(w, "statusLink")->text().contains(QStringLiteral("connected")));
    // 10x real time at 50 Hz: ~500 samples/s of wall time.
    auto* position = find<ScopeWidget>(*w.monitor(), "positionScope");
    auto* duty = find<ScopeWidget>(*w.monitor(), "dutyScope");
    QTRY_VERIFY_WITH_TIMEOUT(position->buffer(0).size() > 200, 5000);
    QCOMPARE(position->channelCount(), 3);
    QVERIFY(duty->buffer(0).size() > 200);
    QTRY_VERIFY_WITH_TIMEOUT(position->plottedPointCount() > 0, 2000);
    QVERIFY(position->redrawCount() > 0);
    QTRY_VERIFY_WITH_TIMEOUT(find<QLabel>(w, "statusRate")->text() != QStringLiteral("0 frames/s"),
                             3000);
    QTRY_VERIFY_WITH_TIMEOUT(find<QLabel>(w, "healthRtt")->text().endsWith(QStringLiteral("ms")),
                             3000);
    // Disconnect through the same button.
    QTest::mouseClick(button, Qt::LeftButton);
    QCOMPARE(button->text(), QStringLiteral("Connect"));
    QVERIFY(find<QLabel>(w, "statusLink")->text().contains(QStringLiteral("disconnected")));
  }

  void estopButtonStopsTheMotor() {
    MainWindow w;
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    QVERIFY(connectSim(w, 5.0));
    auto* sim = w.links().simLink();
    QSignalSpy hello(sim, &DeviceLink::helloReceived);
    QVERIFY(sim->hasDeviceInfo() || hello.wait(2000));
    proto::SetMode open;
    open.mode = proto::Mode::kOpenLoop;
    open.duty = 40.0f;
    QVERIFY(sim->send(open) >= 0);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 40.0f, 2000);
    QTest::mouseClick(find<QPushButton>(w, "estopButton"), Qt::LeftButton);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 0.0f, 1000);
    QVERIFY(
        find<QPlainTextEdit>(w, "logView")->toPlainText().contains(QStringLiteral("E-STOP sent")));
    // Again from another page, with the keyboard shortcut.
    QVERIFY(sim->send(open) >= 0);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 40.0f, 2000);
    w.showPage(4);
    w.activateWindow();
    QVERIFY(QTest::qWaitForWindowActive(&w));
    QTest::keyClick(&w, Qt::Key_Escape);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 0.0f, 1000);
  }

  void linkLossShowsInTheStatusBarWithinOneSecond() {
    MainWindow w;
    w.show();
    QVERIFY(connectSim(w, 5.0));  // loss timeout 200 ms of wall time
    auto* sim = w.links().simLink();
    QSignalSpy hello(sim, &DeviceLink::helloReceived);
    QVERIFY(sim->hasDeviceInfo() || hello.wait(2000));
    auto* status = find<QLabel>(w, "statusLink");
    QVERIFY(status->text().contains(QStringLiteral("connected")));
    QElapsedTimer t;
    t.start();
    sim->setCommLost(true);
    QTRY_VERIFY_WITH_TIMEOUT(status->text().contains(QStringLiteral("LOST")), 1000);
    QVERIFY(t.elapsed() < 1000);
    QVERIFY(find<QLabel>(w, "healthState")->text().contains(QStringLiteral("LOST")));
    QVERIFY(
        find<QPlainTextEdit>(w, "logView")->toPlainText().contains(QStringLiteral("link lost")));
    // The device noticed too and reported a FAULT once the cable is back; the log shows it.
    sim->setCommLost(false);
    QTRY_VERIFY_WITH_TIMEOUT(status->text().contains(QStringLiteral("connected")), 2000);
  }

  void connectionChoiceAndLayoutPersist() {
    {
      MainWindow w;
      w.show();
      find<QDoubleSpinBox>(w, "simSpeedSpin")->setValue(7.5);
      find<QCheckBox>(w, "autoReconnectCheck")->setChecked(false);
      auto* baud = find<QComboBox>(w, "baudCombo");
      baud->setCurrentIndex(baud->findData(460800));
      w.showPage(3);
      w.close();  // saves
    }
    MainWindow again;
    QCOMPARE(find<QDoubleSpinBox>(again, "simSpeedSpin")->value(), 7.5);
    QVERIFY(!find<QCheckBox>(again, "autoReconnectCheck")->isChecked());
    QCOMPARE(find<QComboBox>(again, "baudCombo")->currentData().toInt(), 460800);
    QCOMPARE(again.currentPage(), 3);
    QSettings().clear();
  }
};

QTEST_MAIN(TestMainWindow)
#include "test_main_window.moc"
