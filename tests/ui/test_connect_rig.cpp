// The Connect page's rig (SET_RIG): a serial board (motorlab-sim on a pty, in real time) takes
// the operator's wheel radius, counts per revolution and sensor constants on connect and on
// every edit at rest, its HELLO_ACK shows them, Undo steps back, the spins lock while the motor
// is driven; the simulated device keeps its plant's; the settings keep the rig.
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

namespace {
// The HELLO_ACK's rig as infoRig shows it, the default sensors unless given.
QString rigInfo(const char* geometry,
                const char* sensors = "current 0.045 V/A at 1.500 V, supply 1:10") {
  return QStringLiteral("%1, %2").arg(QLatin1String(geometry), QLatin1String(sensors));
}
}  // namespace

class TestConnectRig : public QObject {
  Q_OBJECT

 private slots:
  void aSerialBoardTakesTheOperatorsRigWithUndoAndOnlyAtRest() {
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
    auto* gain = find<QDoubleSpinBox>(page, "currentGainSpin");
    auto* offset = find<QDoubleSpinBox>(page, "currentOffsetSpin");
    auto* ratio = find<QDoubleSpinBox>(page, "supplyRatioSpin");
    auto* undo = find<QPushButton>(page, "rigUndoButton");
    auto* status = find<QLabel>(page, "rigStatus");
    auto* info = find<QLabel>(page, "infoRig");
    QVERIFY(!undo->isEnabled());  // nothing edited yet
    radius->setValue(0.26);       // before connecting: sent on HELLO
    QVERIFY(undo->isEnabled());

    QVERIFY(links.connectSerial(pty, 115200, false));
    QTRY_COMPARE_WITH_TIMEOUT(status->text(), QStringLiteral("in force"), 3000);
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), rigInfo("0.260 m wheel, 2000 counts/rev"), 2000);

    counts->setValue(4000);  // an edit at rest goes at once
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), rigInfo("0.260 m wheel, 4000 counts/rev"), 2000);
    QCOMPARE(status->text(), QStringLiteral("in force"));
    undo->click();  // back to 2000
    QCOMPARE(counts->value(), 2000);
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), rigInfo("0.260 m wheel, 2000 counts/rev"), 2000);

    // The sensors: cart_18v's 90 mV/A about 1.65 V, a 1:8 divider, one edit each.
    gain->setValue(0.09);
    offset->setValue(1.65);
    ratio->setValue(0.125);
    const QString cartSensors =
        rigInfo("0.260 m wheel, 2000 counts/rev", "current 0.09 V/A at 1.650 V, supply 1:8");
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), cartSensors, 2000);
    QTRY_COMPARE_WITH_TIMEOUT(status->text(), QStringLiteral("in force"), 2000);
    QCOMPARE(links.rig(), (proto::SetRig{0.26f, 2000, 0.09f, 1.65f, 0.125f}));

    // Driving: the spins lock (the device would refuse it); at rest again they unlock.
    QVERIFY(links.link()->send(proto::SetMode{proto::Mode::kOpenLoop, 20.0f}) >= 0);
    const auto anyEnabled = [&] {
      return radius->isEnabled() || counts->isEnabled() || gain->isEnabled() ||
             offset->isEnabled() || ratio->isEnabled();
    };
    QTRY_VERIFY_WITH_TIMEOUT(!anyEnabled(), 2000);
    QVERIFY(!undo->isEnabled());
    QVERIFY(links.link()->send(proto::SetMode{}) >= 0);
    QTRY_VERIFY_WITH_TIMEOUT(radius->isEnabled() && counts->isEnabled() && gain->isEnabled() &&
                                 offset->isEnabled() && ratio->isEnabled(),
                             2000);

    for (int edit = 0; edit < 3; ++edit) undo->click();  // the sensors back, one edit each
    QCOMPARE(gain->value(), 0.045);
    QCOMPARE(offset->value(), 1.5);
    QCOMPARE(ratio->value(), 0.1);
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), rigInfo("0.260 m wheel, 2000 counts/rev"), 2000);
    undo->click();  // to the default 0.13 m
    QTRY_COMPARE_WITH_TIMEOUT(info->text(), rigInfo("0.130 m wheel, 2000 counts/rev"), 2000);
    QVERIFY(!undo->isEnabled());

    links.disconnectLink();
    QCOMPARE(status->text(), QStringLiteral("no device connected"));
    sim.closeWriteChannel();
    if (!sim.waitForFinished(3000)) sim.kill();
  }

  void theSimulatedDeviceKeepsItsPlantsRig() {
    LinkManager links;
    ConnectPage page(links);
    QVERIFY(links.connectSimulated(25.0));
    auto* status = find<QLabel>(page, "rigStatus");
    QTRY_COMPARE_WITH_TIMEOUT(
        status->text(),
        QStringLiteral("the simulated plant's: ") + rigInfo("0.130 m wheel, 2000 counts/rev"),
        2000);
    QTRY_COMPARE_WITH_TIMEOUT(find<QLabel>(page, "infoRig")->text(),
                              rigInfo("0.130 m wheel, 2000 counts/rev"), 2000);
    find<QDoubleSpinBox>(page, "wheelRadiusSpin")->setValue(0.05);  // for real boards
    find<QDoubleSpinBox>(page, "currentGainSpin")->setValue(0.09);
    QTest::qWait(200);
    QCOMPARE(links.simLink()->device()->device().rig(), (proto::SetRig{0.13f, 2000}));
    QCOMPARE(links.rig(), (proto::SetRig{0.05f, 2000, 0.09f}));
  }

  void theRigIsKeptInTheSettings() {
    QTemporaryDir dir;
    QSettings settings(dir.filePath("motorlab.ini"), QSettings::IniFormat);
    {
      LinkManager links;
      ConnectPage page(links);
      find<QDoubleSpinBox>(page, "wheelRadiusSpin")->setValue(0.075);
      find<QSpinBox>(page, "countsPerRevSpin")->setValue(4096);
      find<QDoubleSpinBox>(page, "currentGainSpin")->setValue(0.09);
      find<QDoubleSpinBox>(page, "currentOffsetSpin")->setValue(1.65);
      find<QDoubleSpinBox>(page, "supplyRatioSpin")->setValue(0.125);
      page.saveSettings(settings);
    }
    LinkManager links;
    ConnectPage page(links);
    page.restoreSettings(settings);
    QCOMPARE(find<QDoubleSpinBox>(page, "wheelRadiusSpin")->value(), 0.075);
    QCOMPARE(find<QSpinBox>(page, "countsPerRevSpin")->value(), 4096);
    QCOMPARE(find<QDoubleSpinBox>(page, "currentGainSpin")->value(), 0.09);
    QCOMPARE(find<QDoubleSpinBox>(page, "currentOffsetSpin")->value(), 1.65);
    QCOMPARE(find<QDoubleSpinBox>(page, "supplyRatioSpin")->value(), 0.125);
    QCOMPARE(links.rig(), (proto::SetRig{0.075f, 4096, 0.09f, 1.65f, 0.125f}));
    QVERIFY(!find<QPushButton>(page, "rigUndoButton")->isEnabled());  // restored, not edited
    // A rig out of SET_RIG's range in the file gives way to the default.
    settings.setValue("rig/supplyRatio", 1.5);
    page.restoreSettings(settings);
    QCOMPARE(links.rig(), proto::SetRig{});
    settings.setValue("rig/supplyRatio", 0.125);
    settings.setValue("rig/wheelRadius", 5.0);
    page.restoreSettings(settings);
    QCOMPARE(links.rig(), proto::SetRig{});
  }
};

QTEST_MAIN(TestConnectRig)
#include "test_connect_rig.moc"
