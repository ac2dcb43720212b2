// "QEMU firmware" on the Connect page, offscreen, against the real QEMU image in
// qemu-system-arm (no fakes).
// GIVEN the Connect page over a LinkManager
// WHEN  the image or qemu-system-arm is missing
// THEN  the entry is disabled and its tooltip says which and what to do;
// WHEN  QEMU is chosen and Connect clicked, then Disconnect
// THEN  HELLO_ACK from the image shows the QEMU board in the info labels, and disconnecting
//       ends the QEMU process.
// QEMU runs in real time and its pty notices a new client about once a second, so HELLO_ACK
// takes 1-3 s; ctest runs this alone (RUN_SERIAL). It skips, saying why, when qemu-system-arm
// or the image (the firmware preset's build) is missing.
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFile>
#include <QFileInfo>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

#include "app/link/qemu_link.hpp"
#include "ui/connect/link_manager.hpp"
#include "ui/pages/connect_page.hpp"
#include "ui_test_util.hpp"

using motorlab::app::QemuLink;
using motorlab::ui::ConnectPage;
using motorlab::ui::LinkManager;
using motorlab::test::find;

namespace {

bool rowEnabled(QComboBox* combo, int row) {
  return combo->model()->flags(combo->model()->index(row, 0)).testFlag(Qt::ItemIsEnabled);
}

bool processAlive(qint64 pid) {
  return QFileInfo::exists(QStringLiteral("/proc/%1").arg(pid));
}

}  // namespace

class TestConnectQemu : public QObject {
  Q_OBJECT

 private slots:
  void entrySaysWhyItCannotRun() {
    QTemporaryDir dir;
    QVERIFY(dir.isValid());
    LinkManager links;
    ConnectPage page(links);
    auto* device = find<QComboBox>(page, "deviceCombo");
    auto* image = find<QLineEdit>(page, "qemuImageEdit");
    const int row = device->findData(QStringLiteral("qemu"));
    QVERIFY(row >= 0);

    image->setText(dir.filePath("missing.elf"));
    QVERIFY(!rowEnabled(device, row));
    const QString noImage = device->itemData(row, Qt::ToolTipRole).toString();
    QVERIFY2(noImage.contains(dir.filePath("missing.elf")) && noImage.contains("is not there"),
             qPrintable(noImage));
    QVERIFY(!page.selectChoice(QStringLiteral("qemu")));

    // An image, but no qemu-system-arm on PATH.
    const QString elf = dir.filePath("motorlab-fw-qemu.elf");
    QFile f(elf);
    QVERIFY(f.open(QIODevice::WriteOnly));
    // The header of a 32-bit ARM ELF file: the page checks that much of an image.
    f.write(QByteArray("\x7f"
                       "ELF\x01\x01\x01\0\0\0\0\0\0\0\0\0\x02\0\x28\0",
                       20));
    f.close();
    image->setText(elf);
    const QByteArray path = qgetenv("PATH");
    qputenv("PATH", dir.path().toLocal8Bit());
    page.refreshPorts();
    qputenv("PATH", path);
    QVERIFY(!rowEnabled(device, row));
    QCOMPARE(device->itemData(row, Qt::ToolTipRole).toString(),
             QStringLiteral("qemu-system-arm not found on PATH (Debian: apt install "
                            "qemu-system-arm)"));
    page.refreshPorts();
    if (!QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty()) {
      QVERIFY(rowEnabled(device, row));
      QVERIFY(page.selectChoice(QStringLiteral("qemu")));
      QVERIFY(find<QPushButton>(page, "connectButton")->isEnabled());
      QVERIFY(!find<QDoubleSpinBox>(page, "simSpeedSpin")->isEnabled());  // QEMU is real time
    }
  }

  void connectShowsTheQemuBoardAndDisconnectEndsQemu() {
    if (QStandardPaths::findExecutable(QStringLiteral("qemu-system-arm")).isEmpty())
      QSKIP("qemu-system-arm not found on PATH (Debian: qemu-system-arm)");
    const QString image = QemuLink::defaultImagePath();
    if (!QFileInfo::exists(image)) {
      QSKIP(qPrintable(QStringLiteral("QEMU image %1 not built (cmake --preset firmware && "
                                      "cmake --build --preset firmware)")
                           .arg(image)));
    }
    LinkManager links;
    ConnectPage page(links);
    page.show();
    QVERIFY(QTest::qWaitForWindowExposed(&page));
    auto* device = find<QComboBox>(page, "deviceCombo");
    auto* button = find<QPushButton>(page, "connectButton");
    QCOMPARE(find<QLineEdit>(page, "qemuImageEdit")->text(), image);  // the default
    device->setCurrentIndex(device->findData(QStringLiteral("qemu")));
    QCOMPARE(page.currentChoice(), QStringLiteral("qemu"));

    QTest::mouseClick(button, Qt::LeftButton);
    QCOMPARE(links.kind(), LinkManager::Kind::Qemu);
    QCOMPARE(button->text(), QStringLiteral("Disconnect"));
    QVERIFY(!device->isEnabled());
    QVERIFY(!find<QLineEdit>(page, "qemuImageEdit")->isEnabled());
    const qint64 pid = links.qemuLink()->qemuProcessId();
    QVERIFY(pid > 0);
    QVERIFY(processAlive(pid));

    QTRY_COMPARE_WITH_TIMEOUT(find<QLabel>(page, "infoBoard")->text(),
                              QStringLiteral("QEMU netduinoplus2"), 15000);
    QVERIFY(find<QLabel>(page, "infoFirmware")->text() != QStringLiteral("—"));
    const QString state = find<QLabel>(page, "healthState")->text();
    QVERIFY2(state.startsWith("connected (QEMU netduinoplus2 running motorlab-fw-qemu.elf on "
                              "/dev/pts/"),
             qPrintable(state));

    QTest::mouseClick(button, Qt::LeftButton);
    QCOMPARE(button->text(), QStringLiteral("Connect"));
    QVERIFY(!links.isOpen());
    QTRY_VERIFY_WITH_TIMEOUT(!processAlive(pid), 3000);
    QCOMPARE(find<QLabel>(page, "infoBoard")->text(), QStringLiteral("—"));
    QCOMPARE(find<QLabel>(page, "healthState")->text(), QStringLiteral("disconnected"));
  }
};

QTEST_MAIN(TestConnectQemu)
#include "test_connect_qemu.moc"
