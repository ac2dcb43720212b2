// motorlab-cli: each command's success path and its errors, with exit codes and messages; its
// option parsing and help, and motorlab-sim's.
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
#include <cmath>

#include "fakes/flash_tools.hpp"
#include "golden_core.hpp"  // Table 1's gains on the paper's model, from numpy (tests/core/golden)
#include "tests/app/run_program.hpp"

namespace {

const QString kCommands[] = {"info", "experiment", "identify", "validate", "design",
                             "simulate", "track", "replicate", "flash"};
const QString kPaperModel = QStringLiteral(MOTORLAB_SOURCE_DIR "/resources/models/paper-eq1.json");

using motorlab::test::cli;
using motorlab::test::Run;
using motorlab::test::runProgram;

// The largest difference between a JSON array and golden values, relative to the largest value.
double relativeError(const QJsonArray& got, const double* golden, int n) {
  if (got.size() != n) return INFINITY;
  double diff = 0, largest = 0;
  for (int i = 0; i < n; ++i) {
    diff = std::max(diff, std::abs(got[i].toDouble() - golden[i]));
    largest = std::max(largest, std::abs(golden[i]));
  }
  return diff / largest;
}

}  // namespace

class TestCli : public QObject {
  Q_OBJECT

  QTemporaryDir dir_;
  QString path(const QString& name) const { return dir_.filePath(name); }

 private slots:
  void helpPrintsUsageWithUnitsAndDefaults() {
    Run r = cli({"--help"});
    QCOMPARE(r.code, 0);
    for (const QString& c : kCommands) QVERIFY2(r.out.contains("  " + c + " "), qPrintable(c));
    QVERIFY(r.out.contains("70 internal error"));
    r = cli({"design", "--help"});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.startsWith("usage: motorlab-cli design --model FILE [options]"), qPrintable(r.out));
    // Matched with the wrapping undone (simplified: one space between words).
    const QString help = r.out.simplified();
    QVERIFY2(help.contains(QRegularExpression(
                 R"(--np N +prediction horizon Np \(an integer in \[1, 60\] samples; default 30\))")),
             qPrintable(r.out));
    QVERIFY(help.contains(QRegularExpression(R"(--r R +weight R on the input moves .* \(a number in \(0, 1e\+09\]; default 0\.1\))")));
    QVERIFY(help.contains(QRegularExpression(R"(--umin PCT +lowest duty \(a number in \[-100, 100\] %; default -100\))")));
    QVERIFY(r.err.isEmpty());
    // Every command has its help, with --order's word among identify's.
    for (const QString& c : kCommands) {
      r = cli({c, "--help"});
      QVERIFY2(r.code == 0 && r.out.startsWith("usage: motorlab-cli " + c), qPrintable(c + ": " + r.out + r.err));
    }
    QVERIFY(cli({"identify", "--help"}).out.simplified().contains("an integer in [1, 10] or auto"));
  }

  void optionsAreParsedByTypeAndRange() {
    // --opt=value and --opt value alike; integers as integers, numbers as finite numbers.
    Run r = cli({"--json", "design", "--model=" + kPaperModel, "--np=20", "--nc", "3"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(QJsonDocument::fromJson(r.out.toUtf8()).object()["Np"].toInt(), 20);
    QCOMPARE(QJsonDocument::fromJson(r.out.toUtf8()).object()["Nc"].toInt(), 3);
    // --json after the command works too.
    QCOMPARE(QJsonDocument::fromJson(cli({"design", "--model", kPaperModel, "--json"}).out.toUtf8()).object()["Np"].toInt(), 30);
    const struct {
      QStringList args;
      QString message;
    } refused[] = {
        {{"--np", "30.5"}, "--np must be an integer in [1, 60], got '30.5'"},
        {{"--np=1e1"}, "--np must be an integer in [1, 60], got '1e1'"},
        {{"--np", "61"}, "--np must be an integer in [1, 60], got '61'"},
        {{"--nc", ""}, "--nc must be an integer in [1, 10], got ''"},
        {{"--r", "0"}, "--r must be a number in (0, 1e+09], got '0'"},
        {{"--r", "nan"}, "--r must be a number in (0, 1e+09], got 'nan'"},
        {{"--du", "inf"}, "--du must be a number in (0, 200], got 'inf'"},
        {{"--umax", "abc"}, "--umax must be a number in [-100, 100], got 'abc'"},
        {{"--np"}, "Missing value after '--np'"},
        {{"--duration", "5"}, "design does not take --duration"},
        {{"extra"}, "unexpected argument 'extra'"},
    };
    for (const auto& c : refused) {
      r = cli(QStringList{"design", "--model", kPaperModel} + c.args);
      QVERIFY2(r.code == 64 && r.err.contains(c.message), qPrintable(c.args.join(' ') + ": " + r.err));
      QVERIFY(r.out.isEmpty());
    }
    r = cli({"identify", "--data", "d.csv", "--out", "m.json", "--order", "four"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--order must be an integer in [1, 10] or auto, got 'four'"), qPrintable(r.err));
    r = cli({"--np", "3", "design"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("unknown option '--np' before the command"), qPrintable(r.err));
  }

  void designOnThePaperModelPrintsTable1Gains() {
    // The paper's own model file, as shipped, under the defaults (Table 1).
    Run r = cli({"--json", "design", "--model", kPaperModel});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject g = QJsonDocument::fromJson(r.out.toUtf8()).object();
    QCOMPARE(g["Np"].toInt(), 30);
    QCOMPARE(g["Nc"].toInt(), 4);
    QCOMPARE(g["Ts_s"].toDouble(), 0.02);
    // SET_MPC carries R in single precision: 0.1f moves the gains by ~1e-8 of their size.
    QVERIFY(relativeError(g["Ky"].toArray(), golden::kKy, 2) < 1e-6);
    QVERIFY(relativeError(g["Kmpc"].toArray(), golden::kKmpc, 6) < 1e-6);
    // The text form shows them too (5 significant digits).
    r = cli({"design", "--model", kPaperModel});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.contains(QStringLiteral("Ky   = [%1, 0]").arg(golden::kKy[0], 0, 'g', 5)), qPrintable(r.out));
    QVERIFY2(r.out.contains(QStringLiteral("Kmpc = [%1, %2").arg(golden::kKmpc[0], 0, 'g', 5).arg(golden::kKmpc[1], 0, 'g', 5)), qPrintable(r.out));
  }

  void designSaysWhenTheLoopCannotHoldItsModel() {
    // The paper's model under Table 1: stable, its largest pole the reference's.
    Run r = cli({"design", "--model", kPaperModel});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.contains(QStringLiteral("loop: stable on the model with no constraint active "
                                           "(largest pole |z| %1")
                                .arg(golden::kLoopPaperRadius, 0, 'f', 4)),
             qPrintable(r.out));
    QVERIFY(r.err.isEmpty());
    // Motors slower than Table 1's Np 30 (0.6 s) spans: tau 0.57 s and 1 s, 0.02 m/s per %.
    const auto motor = [&](const QString& name, const QString& pole, const QString& gain) {
      QFile f(path(name));
      if (!f.open(QIODevice::WriteOnly)) return QString();
      f.write(QStringLiteral(R"({"format": "motorlab-model", "version": 1, "method": "test",
        "inputs": [{"name": "duty", "unit": "%"}],
        "outputs": [{"name": "position", "unit": "m"}, {"name": "speed", "unit": "m/s"}],
        "continuous": {"A": [[0, 1], [0, %1]], "B": [[0], [%2]], "C": [[1, 0], [0, 1]],
                       "D": [[0], [0]]}, "Ts_s": 0.02})")
                  .arg(pole, gain)
                  .toUtf8());
      return path(name);
    };
    const QString mid = motor("mid.json", "-1.754385964912281", "0.03508771929824561");
    const QString slow = motor("slow.json", "-1", "0.02");
    // The 0.57 s one: a longer horizon within the device's 50 holds it.
    r = cli({"design", "--model", mid});
    QCOMPARE(r.code, 0);  // the gains are still what was asked for; the warning says the rest
    QVERIFY2(r.err.contains(QStringLiteral("motorlab-cli: warning: the design is UNSTABLE on its "
                                           "own model: a pole at |z| %1")
                                .arg(golden::kMidRadiusNp30, 0, 'f', 4)),
             qPrintable(r.err));
    QVERIFY2(r.err.contains(QStringLiteral("the shortest stable Np with these weights is %1 (")
                                .arg(golden::kMidStableFromNp)),
             qPrintable(r.err));
    r = cli({"design", "--model", mid, "--np", QString::number(golden::kMidStableFromNp)});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.err.isEmpty(), qPrintable(r.err));
    QVERIFY(r.out.contains("loop: stable on the model"));
    // The 1 s one: no Np the device takes holds it (the first is 51), a cheaper move does.
    r = cli({"design", "--model", slow});
    QCOMPARE(r.code, 0);
    const QString verdict =
        QStringLiteral("UNSTABLE on its own model: a pole at |z| %1 grows by e every ")
            .arg(golden::kSlowRadiusNp30, 0, 'f', 4);
    QVERIFY2(r.out.contains("loop: " + verdict), qPrintable(r.out));
    QVERIFY2(r.err.contains(QStringLiteral("no Np up to the device's 50 is stable with these "
                                           "weights; R %1 holds it at Np 30 (|z| %2")
                                .arg(golden::kSlowStableR, 0, 'g', 3)
                                .arg(golden::kSlowStableRRadius, 0, 'f', 4)),
             qPrintable(r.err));
    // The JSON form is the controller file alone; the warning still reaches stderr.
    r = cli({"--json", "design", "--model", slow});
    QCOMPARE(r.code, 0);
    QVERIFY(QJsonDocument::fromJson(r.out.toUtf8()).isObject());
    QVERIFY(r.err.contains(verdict));
    r = cli({"design", "--model", slow, "--r", QString::number(golden::kSlowStableR, 'g', 3)});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.err.isEmpty(), qPrintable(r.err));
  }

  void simHelpAndOptions() {
    Run r = runProgram(QStringLiteral(MOTORLAB_SIM_EXE), {"--help"});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.simplified().contains(QRegularExpression(R"(--time-scale X +device time per wall-clock time .*\(a number in \(0, 100\]; default 1\))")),
             qPrintable(r.out));
    r = runProgram(QStringLiteral(MOTORLAB_SIM_EXE), {"--time-scale=0"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("--time-scale must be a number in (0, 100], got '0'"), qPrintable(r.err));
    r = runProgram(QStringLiteral(MOTORLAB_SIM_EXE), {"--plant"});
    QCOMPARE(r.code, 64);
    r = runProgram(QStringLiteral(MOTORLAB_SIM_EXE), {"--speed", "3"});
    QCOMPARE(r.code, 64);
    QVERIFY2(r.err.contains("unknown option --speed"), qPrintable(r.err));
  }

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
    // replicate never writes over what an operator keeps: a folder that is not empty and not an
    // earlier replication is refused before anything runs, and its file stays as it was.
    QVERIFY(QDir(path("kept")).mkpath("."));
    QFile kept(path("kept/report.md"));
    QVERIFY(kept.open(QIODevice::WriteOnly));
    kept.write("my notes\n");
    kept.close();
    r = cli({"replicate", "--out", path("kept"), "--schedule", "short"});
    QCOMPARE(r.code, 65);
    QVERIFY2(r.err.contains("kept is not empty and holds no earlier replication"), qPrintable(r.err));
    QVERIFY(kept.open(QIODevice::ReadOnly));
    QCOMPARE(kept.readAll(), QByteArray("my notes\n"));
    QCOMPARE(QDir(path("kept")).entryList(QDir::AllEntries | QDir::NoDotAndDotDot).size(), 1);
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
    QVERIFY2(r.err.contains("--schedule must be one of auto, paper, short, got 'weekly'"), qPrintable(r.err));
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
    // The fake st-flash (tests/fakes/flash_tools.hpp; test_flasher covers every tool and
    // outcome) first on PATH.
    QDir bin(path("bin"));
    QVERIFY(bin.mkpath("."));
    QVERIFY(motorlab::test::writeFakeFlashTool(bin.path(), "st-flash"));
    QFile image(path("fw.bin"));
    QVERIFY(image.open(QIODevice::WriteOnly));
    // A Cortex-M vector table (stack pointer in SRAM, a Thumb reset address in flash), then fill.
    image.write(QByteArray::fromHex("00180020c9010008") + QByteArray(1016, '\x5a'));
    image.close();
    QFile text(path("notes.bin"));
    QVERIFY(text.open(QIODevice::WriteOnly));
    text.write("not firmware, a note someone saved with the wrong name\n");
    text.close();
    Run refused = cli({"flash", "--image", path("notes.bin")}, 30000, bin.path());
    QCOMPARE(refused.code, 65);
    QVERIFY2(refused.err.contains("notes.bin"), qPrintable(refused.err));

    Run r = cli({"flash", "--image", path("fw.bin")}, 30000, bin.path());
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.contains("verified", Qt::CaseInsensitive), qPrintable(r.out + r.err));
    qputenv("FAKE_MODE", "noprobe");
    r = cli({"flash", "--image", path("fw.bin")}, 30000, bin.path());
    qunsetenv("FAKE_MODE");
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
