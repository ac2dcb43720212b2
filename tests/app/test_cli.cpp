// motorlab-cli: each command's success path and its errors, with exit codes and messages.
#include <QJsonDocument>
#include <QJsonObject>
#include <QJsonArray>
#include <QDir>
#include <QFileInfo>
#include <QProcess>
#include <QProcessEnvironment>
#include <QStandardPaths>
#include <QTemporaryDir>
#include <QTest>

namespace {

struct Run {
  int code = -1;
  QString out, err;
};

Run cli(const QStringList& args, int timeoutMs = 60000, const QString& pathPrefix = {}) {
  QProcess p;
  if (!pathPrefix.isEmpty()) {
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("PATH", pathPrefix + ":" + env.value("PATH"));
    p.setProcessEnvironment(env);
  }
  p.start(QStringLiteral(MOTORLAB_CLI_EXE), args);
  Run r;
  if (!p.waitForFinished(timeoutMs)) {
    p.kill();
    p.waitForFinished();
    r.err = "timed out";
    return r;
  }
  r.code = p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -2;
  r.out = QString::fromUtf8(p.readAllStandardOutput());
  r.err = QString::fromUtf8(p.readAllStandardError());
  return r;
}

}  // namespace

class TestCli : public QObject {
  Q_OBJECT

  QTemporaryDir dir_;
  QString path(const QString& name) const { return dir_.filePath(name); }

 private slots:
  void usageErrorsExitWith64AndSayWhy() {
    Run r = cli({});
    QCOMPARE(r.code, 64);
    QVERIFY(r.err.contains("no command given"));
    r = cli({"frobnicate"});
    QCOMPARE(r.code, 64);
    QVERIFY(r.err.contains("unknown command 'frobnicate'"));
    r = cli({"identify", "--data", "x.csv", "--out", "m.json", "--device", "sim"});
    QCOMPARE(r.code, 64);
    QVERIFY(r.err.contains("identify does not take --device"));
    r = cli({"experiment", "--device", "sim", "--out", path("e.csv"), "--amplitude", "150"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--amplitude must be a number in [1, 100]"), qPrintable(r.err));
    r = cli({"track", "--device", "sim", "--model", "m.json"});
    QCOMPARE(r.code, 64);
    QVERIFY(r.err.contains("track needs --out"));
    r = cli({"info", "--device", "sim:abc"});
    QCOMPARE(r.code, 64);
    QVERIFY(r.err.contains("time scale"));
  }

  void dataErrorsExitWith65AndNameTheFile() {
    Run r = cli({"identify", "--data", path("missing.csv"), "--out", path("m.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("missing.csv"), qPrintable(r.err));
    QFile bad(path("bad.csv"));
    QVERIFY(bad.open(QIODevice::WriteOnly));
    bad.write("time,duty,position\n0,1,2\n0.02,x,3\n");
    bad.close();
    r = cli({"identify", "--data", path("bad.csv"), "--out", path("m.json")});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("line 3"), qPrintable(r.err));
    r = cli({"validate", "--model", path("nope.json"), "--data", path("bad.csv")});
    QCOMPARE(r.code, 65);
    QVERIFY(r.err.contains("nope.json"));
  }

  void aDeviceThatDoesNotAnswerExitsWith69() {
    Run r = cli({"info", "--device", "/dev/motorlab-no-such-port"});
    QCOMPARE(r.code, 69);
    QVERIFY2(r.err.contains("motorlab-no-such-port"), qPrintable(r.err));
    // QEMU with an image that is not there: a device error naming the image.
    r = cli({"info", "--device", "qemu:" + path("no-such-image.elf")});
    QCOMPARE(r.code, 69);
    QVERIFY2(r.err.contains(path("no-such-image.elf") + " not found"), qPrintable(r.err));
    r = cli({"info", "--device", "qemu:"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("qemu:IMAGE needs an image path"), qPrintable(r.err));
    r = cli({"replicate", "--out", path("rep"), "--schedule", "weekly"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--schedule must be auto, paper or short, got 'weekly'"), qPrintable(r.err));
  }

  void infoFromTheFirmwareInQemu() {
    if (QStandardPaths::findExecutable("qemu-system-arm").isEmpty()) QSKIP("qemu-system-arm not found on PATH");
    const QString image = qEnvironmentVariable("MOTORLAB_QEMU_IMAGE", QStringLiteral(MOTORLAB_QEMU_IMAGE_DEFAULT));
    if (!QFileInfo::exists(image)) QSKIP(qPrintable(image + " not built (firmware preset)"));
    const Run r = cli({"--json", "info", "--device", "qemu:" + image});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject info = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(info["board"].toInt(), 2);  // protocol::Board::kQemuNetduinoplus2
    QCOMPARE(info["control_period_us"].toInt(), 20000);
    // The same image without QEMU on PATH: a device error that says what is missing.
    QTemporaryDir emptyBin;
    QProcess p;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("PATH", emptyBin.path());
    p.setProcessEnvironment(env);
    p.start(QStringLiteral(MOTORLAB_CLI_EXE), {"info", "--device", "qemu:" + image});
    QVERIFY(p.waitForFinished(10000));
    QCOMPARE(p.exitCode(), 69);
    QVERIFY(QString::fromUtf8(p.readAllStandardError()).contains("qemu-system-arm not found on PATH"));
  }

  void flashReportsToolOutcomesWithExitCodes() {
    // A fake st-flash on PATH that prints what stlink-tools 1.7 prints (see test_flasher.cpp for
    // the full set of tools and outcomes).
    QDir bin(path("bin"));
    QVERIFY(bin.mkpath("."));
    QFile tool(bin.filePath("st-flash"));
    QVERIFY(tool.open(QIODevice::WriteOnly));
    tool.write("#!/bin/sh\necho \"st-flash 1.7.0\"\n"
               "if [ -n \"$FAKE_NOPROBE\" ]; then echo \"WARN usb.c: Couldn't find any ST-Link devices\" >&2; exit 255; fi\n"
               "echo \"INFO common.c: F4xx: 192 KiB SRAM, 1024 KiB flash in at least 16 KiB pages.\" >&2\n"
               "echo \"INFO common.c: Starting verification of write complete\" >&2\n"
               "echo \"INFO common.c: Flash written and verified! jolly good!\" >&2\n");
    tool.close();
    tool.setPermissions(QFile::ReadOwner | QFile::WriteOwner | QFile::ExeOwner);
    QFile image(path("fw.bin"));
    QVERIFY(image.open(QIODevice::WriteOnly));
    image.write(QByteArray(1024, '\x5a'));
    image.close();

    Run r = cli({"flash", "--image", path("fw.bin")}, 30000, bin.path());
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.contains("verified", Qt::CaseInsensitive), qPrintable(r.out + r.err));
    qputenv("FAKE_NOPROBE", "1");
    r = cli({"flash", "--image", path("fw.bin")}, 30000, bin.path());
    qunsetenv("FAKE_NOPROBE");
    QCOMPARE(r.code, 69);
    QVERIFY2(r.err.contains("ST-LINK", Qt::CaseInsensitive), qPrintable(r.err));
    r = cli({"flash", "--image", path("missing.bin")}, 30000, bin.path());
    QCOMPARE(r.code, 65);
    r = cli({"flash", "--image", path("fw.bin"), "--tool", "jtag"});
    QCOMPARE(r.code, 64);
  }

  void theWholeWorkflowOnTheSimulatedDevice() {
    Run r = cli({"--json", "info", "--device", "sim"});
    QCOMPARE(r.code, 0);
    const QJsonObject info = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(info["max_nx"].toInt(), 6);
    QCOMPARE(info["control_period_us"].toInt(), 20000);

    const QString est = path("est.csv"), val = path("val.csv"), model = path("model.json");
    r = cli({"experiment", "--device", "sim", "--out", est, "--seed", "11", "--duration", "40"});
    QCOMPARE(r.code, 0);
    QVERIFY(r.err.contains("experiment: 50 %"));  // progress on stderr
    r = cli({"experiment", "--device", "sim", "--out", est});
    QCOMPARE(r.code, 65);  // never overwrites a recording
    QVERIFY(r.err.contains("exists"));
    QCOMPARE(cli({"experiment", "--device", "sim", "--out", val, "--seed", "12", "--duration", "40"}).code, 0);

    r = cli({"--json", "identify", "--data", est, "--out", model});
    QCOMPARE(r.code, 0);
    QVERIFY(r.err.contains("PEM iteration"));
    r = cli({"--json", "validate", "--model", model, "--data", val, "--min-fit", "80"});
    QCOMPARE(r.code, 0);
    const QJsonObject v = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QVERIFY(v["fit_percent"].toArray()[0].toDouble() > 85.0);
    QVERIFY(v["fit_percent"].toArray()[1].toDouble() > 85.0);
    QCOMPARE(cli({"validate", "--model", model, "--data", val, "--min-fit", "99.99"}).code, 1);

    r = cli({"--json", "design", "--model", model, "--out", path("ctrl.json")});
    QCOMPARE(r.code, 0);
    const QJsonObject g = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(g["Np"].toInt(), 30);
    QCOMPARE(g["Kmpc"].toArray().size(), 6);  // [dx (4); y (2)]
    QVERIFY(g["Ky"].toArray()[0].toDouble() != 0.0);
    QCOMPARE(g["Ky"].toArray()[1].toDouble(), 0.0);  // speed has no weight
    QVERIFY(QFile::exists(path("ctrl.json")));
    r = cli({"design", "--model", model, "--np", "5", "--nc", "6"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--nc: Nc = 6: 1 <= Nc <= min(Np, maxNc), here 1 .. 5"),
             qPrintable(r.err));
    r = cli({"--json", "simulate", "--model", model, "--reference", "sine", "--duration", "30"});
    QCOMPARE(r.code, 0);
    const double plain = QJsonDocument::fromJson(r.out.toUtf8()).object()["rms_error_m"].toDouble();
    r = cli({"--json", "simulate", "--model", model, "--reference", "sine", "--duration", "30", "--preview"});
    QCOMPARE(r.code, 0);
    const double preview = QJsonDocument::fromJson(r.out.toUtf8()).object()["rms_error_m"].toDouble();
    QVERIFY2(preview < 0.5 * plain, qPrintable(QStringLiteral("%1 vs %2").arg(preview).arg(plain)));

    r = cli({"--json", "track", "--device", "sim", "--model", model, "--out", path("step.csv"), "--duration", "10"});
    QCOMPARE(r.code, 0);
    const QJsonObject t = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QVERIFY2(t["final_error_m"].toDouble() < 0.1, qPrintable(r.out));
    QVERIFY(QFile::exists(path("step.csv")));
  }
};

QTEST_GUILESS_MAIN(TestCli)
#include "test_cli.moc"
