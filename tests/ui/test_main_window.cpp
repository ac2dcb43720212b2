// The main window offscreen on the simulated device, driven through its widgets (found by
// objectName): connect on the Connect page, telemetry reaches the four scopes, E-STOP stops
// the motor and latches it until Clear, Esc on an open drop-down stops only while the motor is
// driven, link loss is in the status bar within 1 s, the connection choice persists; the safety
// limits have Undo; a broken session file and a QEMU image that is not firmware are named as
// such.
#include <QApplication>
#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QDir>
#include <QFileInfo>
#include <QLabel>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include "app/link/qemu_link.hpp"
#include "app/link/sim_link.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/main_window.hpp"
#include "ui/pages/connect_page.hpp"
#include "ui/pages/experiment_page.hpp"
#include "ui/pages/monitor_panel.hpp"
#include "ui/scope/scope_widget.hpp"
#include "ui/workflow/workspace.hpp"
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

  // Waits for the wheel to stop, then Clear: true once the device is armed again.
  static bool clearWhenAtRest(MainWindow& w) {
    auto* sim = w.links().simLink();
    if (!QTest::qWaitFor([&] { return std::abs(sim->device()->board().plant().speed()) < 1e-6; },
                         5000)) {
      return false;
    }
    return QTest::qWaitFor(
        [&] {
          if (w.links().link()->deviceLatch() == proto::FaultCode::kNone) return true;
          w.clearFault();
          return false;
        },
        3000);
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

  // Connected from outside the page (motorlab --sim-speed, the demo): the page shows the speed
  // the simulated device really runs at.
  // A QEMU image that is not the firmware (a text file, a host program) is refused with why,
  // where it used to start QEMU, which crashed on the first instruction ("Lockup").
  void qemuRefusesAnImageThatIsNotFirmware() {
    if (QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty())
      QSKIP("qemu-system-arm not on PATH: the entry says that first");
    QTemporaryDir dir;
    QVERIFY(dir.isValid());
    const auto write = [&](const char* name, const QByteArray& bytes) {
      const QString path = dir.filePath(QString::fromLatin1(name));
      QFile f(path);
      if (!f.open(QIODevice::WriteOnly)) qWarning("cannot write %s", name);
      f.write(bytes);
      return path;
    };
    const QString text = write("notes.elf", "hello\n");
    // The header of a 32-bit little-endian ARM ELF file, as the firmware build writes it.
    QByteArray armHeader("\x7f" "ELF\x01\x01\x01\0\0\0\0\0\0\0\0\0\x02\0\x28\0", 20);
    const QString arm = write("firmware.elf", armHeader + QByteArray(100, '\0'));
    MainWindow w;
    auto* page = w.connectPage();
    auto* device = find<QComboBox>(w, "deviceCombo");
    const int qemu = device->findData(QStringLiteral("qemu"));
    const auto enabled = [&] {
      return device->model()->flags(device->model()->index(qemu, 0)).testFlag(Qt::ItemIsEnabled);
    };
    page->setQemuImage(text);
    QVERIFY(!enabled());
    QCOMPARE(device->itemData(qemu, Qt::ToolTipRole).toString(),
             QStringLiteral("The QEMU image %1: not an ELF file (it does not start with the ELF "
                            "header); choose the firmware image (motorlab-fw-qemu.elf)")
                 .arg(text));
    QVERIFY(!page->selectChoice(QStringLiteral("qemu")));
    page->setQemuImage(arm);
    QVERIFY(enabled());
    QVERIFY(page->selectChoice(QStringLiteral("qemu")));
    page->setQemuImage(text);  // chosen, then the path edited: Connect says why it is off
    auto* connect = find<QPushButton>(w, "connectButton");
    QVERIFY(!connect->isEnabled());
    QVERIFY2(connect->toolTip().contains(QStringLiteral("not an ELF file")), qPrintable(connect->toolTip()));
    QVERIFY(!page->connectCurrent());
    QVERIFY(w.links().link() == nullptr);
  }

  void aSimulatedDeviceConnectedElsewhereShowsItsSpeed() {
    MainWindow w;
    QVERIFY(w.links().connectSimulated(12.5));
    QCOMPARE(find<QDoubleSpinBox>(w, "simSpeedSpin")->value(), 12.5);
    w.links().disconnectLink();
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
    QVERIFY(clearWhenAtRest(w));
    // Again from another page, with each key.
    for (const auto& key : {std::pair{Qt::Key_Escape, Qt::KeyboardModifiers{}},
                            std::pair{Qt::Key_Space, Qt::KeyboardModifiers{Qt::ControlModifier}}}) {
      QVERIFY(sim->send(open) >= 0);
      QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 40.0f, 2000);
      w.showPage(4);
      w.activateWindow();
      QVERIFY(QTest::qWaitForWindowActive(&w));
      QTest::keyClick(&w, key.first, key.second);
      QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 0.0f, 1000);
      QVERIFY(clearWhenAtRest(w));
    }
  }

  void clearAfterEstopReArmsOnlyOnceTheWheelIsAtRest() {
    MainWindow w;
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    // Real time, from 2 m/s: the wheel coasts for about 1.5 s, so the refused Clear below finds
    // it still turning however loaded the host (at 5x from 1 m/s it coasted 0.15 s of wall time,
    // and a loaded host saw it at rest first).
    QVERIFY(connectSim(w, 1.0));
    auto* sim = w.links().simLink();
    QSignalSpy hello(sim, &DeviceLink::helloReceived);
    QVERIFY(sim->hasDeviceInfo() || hello.wait(2000));
    auto* banner = find<QWidget>(w, "stoppedBanner");
    auto* text = find<QLabel>(w, "stoppedText");
    auto* clear = find<QPushButton>(w, "clearFaultButton");
    QVERIFY(!banner->isVisible());
    QVERIFY(sim->send(proto::SetMode{proto::Mode::kOpenLoop, 60.0f}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(sim->device()->board().plant().speed() > 2.0, 5000);
    QTest::mouseClick(find<QPushButton>(w, "estopButton"), Qt::LeftButton);
    QTRY_VERIFY_WITH_TIMEOUT(banner->isVisible(), 1000);
    QCOMPARE(text->text(), QStringLiteral("Stopped: E-STOP. Clear to continue."));
    // Latched: the device refuses motion until cleared.
    QSignalSpy nacks(sim, &DeviceLink::nackReceived);
    QVERIFY(sim->send(proto::SetMode{proto::Mode::kOpenLoop, 60.0f}) >= 0);
    QVERIFY(nacks.wait(1000));
    QCOMPARE(nacks.last().at(0).value<proto::Nack>().code, proto::Error::kLatched);
    QCOMPARE(sim->device()->board().duty(), 0.0f);
    // Clear while the wheel still coasts: refused, and the banner says why.
    QVERIFY(std::abs(sim->device()->board().plant().speed()) > 0.05);
    QTest::mouseClick(clear, Qt::LeftButton);
    QTRY_VERIFY_WITH_TIMEOUT(text->text().contains(QStringLiteral("still turns")), 1000);
    QVERIFY(banner->isVisible());
    // At rest, Clear (its key) re-arms: the banner goes and the motor can run again.
    QTRY_VERIFY_WITH_TIMEOUT(std::abs(sim->device()->board().plant().speed()) < 1e-6, 5000);
    QTest::qWait(150);  // the device's 100 ms of stillness
    w.activateWindow();
    QVERIFY(QTest::qWaitForWindowActive(&w));
    QTest::keyClick(&w, Qt::Key_R, Qt::ControlModifier | Qt::ShiftModifier);
    QTRY_VERIFY_WITH_TIMEOUT(!banner->isVisible(), 2000);
    QCOMPARE(sim->device()->device().latch(), proto::FaultCode::kNone);
    QVERIFY(sim->send(proto::SetMode{proto::Mode::kOpenLoop, 30.0f}) >= 0);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 30.0f, 2000);
  }

  void escOnAnOpenDropDownStopsOnlyWhileTheMotorIsDriven() {
    MainWindow w;
    w.show();
    QVERIFY(QTest::qWaitForWindowExposed(&w));
    QVERIFY(connectSim(w, 5.0));
    auto* sim = w.links().simLink();
    QSignalSpy hello(sim, &DeviceLink::helloReceived);
    QVERIFY(sim->hasDeviceInfo() || hello.wait(2000));
    w.showPage(w.experimentPage());
    auto* combo = find<QComboBox>(*w.experimentPage(), "kindCombo");
    QTRY_VERIFY_WITH_TIMEOUT(!w.motorDriven() && combo->isVisible(), 2000);
    // Idle: Esc closes the drop-down, and nothing is stopped (the device is not latched).
    combo->showPopup();
    QTRY_VERIFY_WITH_TIMEOUT(QApplication::activePopupWidget() != nullptr, 1000);
    QTest::keyClick(QApplication::activePopupWidget(), Qt::Key_Escape);
    QTRY_VERIFY_WITH_TIMEOUT(QApplication::activePopupWidget() == nullptr, 1000);
    QTest::qWait(100);
    QCOMPARE(sim->device()->device().latch(), proto::FaultCode::kNone);
    QVERIFY(!find<QPlainTextEdit>(w, "logView")->toPlainText().contains(QStringLiteral("E-STOP")));
    // Driven: the same Esc on the open drop-down stops the motor.
    QVERIFY(sim->send(proto::SetMode{proto::Mode::kOpenLoop, 40.0f}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(w.motorDriven(), 2000);
    combo->showPopup();
    QTRY_VERIFY_WITH_TIMEOUT(QApplication::activePopupWidget() != nullptr, 1000);
    QTest::keyClick(QApplication::activePopupWidget(), Qt::Key_Escape);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->board().duty(), 0.0f, 1000);
    QCOMPARE(sim->device()->device().latch(), proto::FaultCode::kEstop);
    if (QApplication::activePopupWidget() != nullptr) combo->hidePopup();
  }

  void safetyLimitsReachTheDeviceAndItsCountersShow() {
    MainWindow w;
    w.show();
    QVERIFY(connectSim(w, 10.0));
    auto* sim = w.links().simLink();
    // On by default, sent as the device answers HELLO.
    const proto::SetLimits defaults = motorlab::ui::LinkManager::defaultSafetyLimits();
    QVERIFY(defaults.positionWindow > 0.0f && defaults.maxDivergence > 0.0f);
    QTRY_VERIFY_WITH_TIMEOUT(sim->device()->device().limits() == defaults, 2000);
    QTRY_COMPARE_WITH_TIMEOUT(find<QLabel>(w, "limitsStatus")->text(), QStringLiteral("in force"),
                              1000);
    // A change goes to the device at once while it is idle.
    find<QDoubleSpinBox>(w, "positionWindowSpin")->setValue(2.5);
    QTRY_COMPARE_WITH_TIMEOUT(sim->device()->device().limits().positionWindow, 2.5f, 1000);
    // The device's own counters, once a second, beside the host's.
    QTRY_VERIFY_WITH_TIMEOUT(
        find<QLabel>(w, "healthDevice")->text().startsWith(QStringLiteral("CRC 0, framing 0")),
        3000);
    QVERIFY(find<QLabel>(w, "statusErrors")->text().contains(QStringLiteral("device: CRC 0")));
    QSettings().clear();
  }

  // A mistyped limit is one Undo from the last good one, on the device too; restoring the
  // settings at start is not an edit.
  void safetyLimitsHaveUndo() {
    MainWindow w;
    w.show();
    QVERIFY(connectSim(w, 10.0));
    auto* sim = w.links().simLink();
    const proto::SetLimits defaults = motorlab::ui::LinkManager::defaultSafetyLimits();
    QTRY_VERIFY_WITH_TIMEOUT(sim->device()->device().limits() == defaults, 2000);
    auto* undo = find<QPushButton>(w, "limitsUndoButton");
    auto* window = find<QDoubleSpinBox>(w, "positionWindowSpin");
    auto* divergence = find<QDoubleSpinBox>(w, "divergenceSpin");
    QVERIFY(undo != nullptr && window != nullptr && divergence != nullptr);
    QVERIFY(!undo->isEnabled());
    window->setValue(0.0);  // "off": the slip an operator makes
    divergence->setValue(3.0);
    QTRY_VERIFY_WITH_TIMEOUT(sim->device()->device().limits() == (proto::SetLimits{0.0f, 3.0f}), 1000);
    QVERIFY(undo->isEnabled());
    undo->click();
    QCOMPARE(divergence->value(), static_cast<double>(defaults.maxDivergence));
    QCOMPARE(window->value(), 0.0);
    QTRY_VERIFY_WITH_TIMEOUT(
        sim->device()->device().limits() == (proto::SetLimits{0.0f, defaults.maxDivergence}), 1000);
    undo->click();
    QCOMPARE(window->value(), static_cast<double>(defaults.positionWindow));
    QTRY_VERIFY_WITH_TIMEOUT(sim->device()->device().limits() == defaults, 1000);
    QVERIFY(!undo->isEnabled());

    QSettings settings;
    settings.setValue(QStringLiteral("safety/positionWindow"), 4.0);
    MainWindow restored;
    restored.restoreSettings();
    QCOMPARE(find<QDoubleSpinBox>(restored, "positionWindowSpin")->value(), 4.0);
    QCOMPARE(restored.links().safetyLimits().positionWindow, 4.0f);
    QVERIFY(!find<QPushButton>(restored, "limitsUndoButton")->isEnabled());
    settings.remove(QStringLiteral("safety/positionWindow"));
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

  // Session > Open on a folder whose session.json is empty or binary, or whose model is: the
  // message (the dialog's, the log's) names the file and says what it is, not what the JSON
  // parser made of its first byte.
  void aBrokenSessionFileIsNamedAsSuch() {
    QTemporaryDir dir;
    QVERIFY(dir.isValid());
    const auto write = [&](const QString& path, const QByteArray& bytes) {
      QVERIFY(QDir().mkpath(QFileInfo(path).path()));
      QFile f(path);
      QVERIFY(f.open(QIODevice::WriteOnly));
      f.write(bytes);
    };
    QByteArray binary("\x7f" "ELF\x02\x01\x01\0\0\0{\n", 12);
    binary = binary.repeated(100);
    const QString empty = dir.filePath(QStringLiteral("empty/session.json"));
    const QString bin = dir.filePath(QStringLiteral("binary/session.json"));
    write(empty, {});
    write(bin, binary);
    for (const auto& [manifest, says] :
         {std::pair{empty, QStringLiteral("the file is empty")},
          std::pair{bin, QStringLiteral("not a text file (it holds binary data)")}}) {
      motorlab::ui::Workspace ws;
      QString error;
      QVERIFY(!ws.openSession(QFileInfo(manifest).path(), error));
      QCOMPARE(error, manifest + QStringLiteral(": ") + says);
    }
    // A good manifest with a binary model: the session opens, the model is refused by name.
    const QString folder = dir.filePath(QStringLiteral("model"));
    write(folder + QStringLiteral("/session.json"),
          R"({"format": "motorlab-session", "version": 1, "name": "m",
              "created": "2026-12-25T10:00:00Z",
              "entries": [{"kind": "model", "path": "models/m.json", "summary": "",
                           "created": "2026-12-25T10:00:00Z"}]})");
    write(folder + QStringLiteral("/models/m.json"), binary);
    motorlab::ui::Workspace ws;
    QString error;
    QVERIFY2(ws.openSession(folder, error), qPrintable(error));
    QCOMPARE(ws.refusedFiles(),
             QStringList{QDir(folder).filePath(QStringLiteral("models/m.json")) +
                         QStringLiteral(": not a text file (it holds binary data)")});
    QVERIFY(ws.model() == nullptr);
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
