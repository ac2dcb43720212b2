// The Connect page's rig geometry (SET_RIG): a serial board (motorlab-sim on a pty, in real
// time) takes the operator's wheel radius and counts per revolution on connect and on every edit
// at rest, its HELLO_ACK shows them, Undo steps back, the spins lock while the motor is driven;
// the simulated device keeps its plant's; the settings keep the geometry.
#include <QDoubleSpinBox>
#include <QLabel>
#include <QProcess>
#include <QPushButton>
#include <QSettings>
#include <QSignalSpy>
#include <QSpinBox>
#include <QTemporaryDir>
#include <QTest>

#include "app/link/sim_link.hpp"
#include "firmware/boards/host/host_board.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/connect_page.hpp"
#include "ui_test_util.hpp"

using motorlab::app::DeviceLink;
using motorlab::test::find;
using motorlab::ui::ConnectPage;
using motorlab::ui::LinkManager;
namespace proto = motorlab::protocol;

class TestConnectRig : public QObject {
  Q_OBJECT

 private slots:
  void aSerialBoardTakesTheOperatorsGeometryWithUndoAndOnlyAtRest() {
    QProcess sim;
    sim.setProgram(QStringLiteral(MOTORLAB_SIM_EXE));
    sim.setArguments({"--time-scale", "1", "--until-stdin-closes"});
    sim.start();
    QVERIFY(sim.waitForStarted(5000));
    QVERIFY(sim.waitForReadyRead(5000));
    const QString pty = QString::fromLocal8Bit(sim.readLine()).trimmed();
    QVERIFY2(pty.startsWith("/dev/pts/"), qPrintable(pty));

    LinkManager links;
    ConnectPage page(links);
    auto* radius = find<QDoubleSpinBox>(page, "wheelRadiusSpin");
    auto* counts = find<QSpinBox>(page, "countsPerRevSpin");
    auto* undo = find<QPushButton>(page, "rigUndoButton");
    auto* status = find<QLabel>(page, "rigStatus");
    auto* info = find<QLabel>(page, "infoRig");
    QVERIFY(!undo->isEnabled());  // nothing edited yet
    radius->setValue(0.26);       // before connecting: sent on HELLO
    QVERIFY(undo->isEnabled());

    QVERIFY(links.connectSerial(pty, 115200, false));
    QTRY_COMPARE_WITH_TIMEOUT(status->text(), QStringLiteral("in force"), 3000);
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), QStringLiteral("0.260 m wheel, 2000 counts/rev"), 2000);

    counts->setValue(4000);  // an edit at rest goes at once
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), QStringLiteral("0.260 m wheel, 4000 counts/rev"), 2000);
    QCOMPARE(status->text(), QStringLiteral("in force"));
    undo->click();  // back to 2000
    QCOMPARE(counts->value(), 2000);
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), QStringLiteral("0.260 m wheel, 2000 counts/rev"), 2000);

    // Driving: the spins lock (the device would refuse it); at rest again they unlock.
    QVERIFY(links.link()->send(proto::SetMode{proto::Mode::kOpenLoop, 20.0f}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(!radius->isEnabled() && !counts->isEnabled(), 2000);
    QVERIFY(!undo->isEnabled());
    QVERIFY(links.link()->send(proto::SetMode{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(radius->isEnabled() && counts->isEnabled(), 2000);

    undo->click();  // to the default 0.13 m
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), QStringLiteral("0.130 m wheel, 2000 counts/rev"), 2000);
    QVERIFY(!undo->isEnabled());

    links.disconnectLink();
    QCOMPARE(status->text(), QStringLiteral("no device connected"));
    sim.closeWriteChannel();
    if (!sim.waitForFinished(3000)) sim.kill();
  }

  void theSimulatedDeviceKeepsItsPlantsGeometry() {
    LinkManager links;
    ConnectPage page(links);
    QVERIFY(links.connectSimulated(25.0));
    auto* status = find<QLabel>(page, "rigStatus");
    QTRY_COMPARE_WITH_TIMEOUT(
        status->text(), QStringLiteral("the simulated plant's: 0.130 m wheel, 2000 counts/rev"),
        2000);
    QTRY_COMPARE_WITH_TIMEOUT(find<QLabel>(page, "infoRig")->text(),
                              QStringLiteral("0.130 m wheel, 2000 counts/rev"), 2000);
    find<QDoubleSpinBox>(page, "wheelRadiusSpin")->setValue(0.05);  // for real boards
    QTest::qWait(200);
    QCOMPARE(links.simLink()->device()->device().rig(), (proto::SetRig{0.13f, 2000}));
    QCOMPARE(links.rigGeometry(), (proto::SetRig{0.05f, 2000}));
  }

  void theGeometryIsKeptInTheSettings() {
    QTemporaryDir dir;
    QSettings settings(dir.filePath("motorlab.ini"), QSettings::IniFormat);
    {
      LinkManager links;
      ConnectPage page(links);
      find<QDoubleSpinBox>(page, "wheelRadiusSpin")->setValue(0.075);
      find<QSpinBox>(page, "countsPerRevSpin")->setValue(4096);
      page.saveSettings(settings);
    }
    LinkManager links;
    ConnectPage page(links);
    page.restoreSettings(settings);
    QCOMPARE(find<QDoubleSpinBox>(page, "wheelRadiusSpin")->value(), 0.075);
    QCOMPARE(find<QSpinBox>(page, "countsPerRevSpin")->value(), 4096);
    QCOMPARE(links.rigGeometry(), (proto::SetRig{0.075f, 4096}));
    QVERIFY(!find<QPushButton>(page, "rigUndoButton")->isEnabled());  // restored, not edited
    // A geometry out of SET_RIG's range in the file gives way to the default.
    settings.setValue("rig/wheelRadius", 5.0);
    page.restoreSettings(settings);
    QCOMPARE(links.rigGeometry(), proto::SetRig{});
  }
};

QTEST_MAIN(TestConnectRig)
#include "test_connect_rig.moc"
