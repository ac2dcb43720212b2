// The option tables of motorlab-cli and motorlab-sim (app/command_line): typed parsing, ranges,
// words for values, defaults, required options and the help text, without starting a process.
#include <QTest>

#include "app/command_line/command_options.hpp"

using namespace motorlab::app::cli;

namespace {

const CommandSpec kSpec{
    "identify",
    "fit a model",
    "Fits a model.",
    {OptionSpec::text("data", "FILE", "the recording").needed(),
     OptionSpec::integer("order", "N", "", "4", 1, 8, "model order").orWord("auto", 0),
     OptionSpec::number("smooth", "HZ", "Hz", "8", 0, 1000, "low-pass"),
     OptionSpec::number("r", "R", "", "0.1", 0, 10, "weight").above(),
     OptionSpec::choice("reference", {"step", "sine"}, "step", "reference"),
     OptionSpec::flag("preview", "preview")}};

ParseResult parse(const QStringList& args) { return parseCommand(kSpec, args); }

}  // namespace

class TestCommandOptions : public QObject {
  Q_OBJECT

 private slots:
  void defaultsAndBothSpellings() {
    ParseResult r = parse({"--data", "d.csv"});
    QCOMPARE(r.status, ParseResult::Status::kOk);
    QCOMPARE(r.options.text("data"), QStringLiteral("d.csv"));
    QCOMPARE(r.options.integer("order"), qint64{4});
    QCOMPARE(r.options.number("smooth"), 8.0);
    QCOMPARE(r.options.text("reference"), QStringLiteral("step"));
    QVERIFY(!r.options.flag("preview"));
    QVERIFY(!r.options.isSet("order"));
    r = parse({"--data=d.csv", "--order=6", "--smooth", "2.5", "--preview", "--reference=sine"});
    QCOMPARE(r.status, ParseResult::Status::kOk);
    QCOMPARE(r.options.integer("order"), qint64{6});
    QVERIFY(r.options.isSet("order"));
    QCOMPARE(r.options.number("smooth"), 2.5);
    QVERIFY(r.options.flag("preview"));
    QCOMPARE(r.options.text("reference"), QStringLiteral("sine"));
  }

  void aWordStandsForItsValue() {
    // --order auto is the library's automatic order (0).
    const ParseResult r = parse({"--data", "d.csv", "--order", "auto"});
    QCOMPARE(r.status, ParseResult::Status::kOk);
    QCOMPARE(r.options.integer("order"), qint64{0});
  }

  void valuesAreCheckedByTypeAndRange() {
    const struct {
      QStringList args;
      QString error;
    } cases[] = {
        {{"--order", "4.5"}, "--order must be an integer in [1, 8] or auto, got '4.5'"},
        {{"--order", "9"}, "--order must be an integer in [1, 8] or auto, got '9'"},
        {{"--order", "0x4"}, "--order must be an integer in [1, 8] or auto, got '0x4'"},
        {{"--smooth", "fast"}, "--smooth must be a number in [0, 1000], got 'fast'"},
        {{"--smooth", "-1"}, "--smooth must be a number in [0, 1000], got '-1'"},
        {{"--r", "0"}, "--r must be a number in (0, 10], got '0'"},
        {{"--r", "inf"}, "--r must be a number in (0, 10], got 'inf'"},
        {{"--reference", "ramp"}, "--reference must be one of step, sine, got 'ramp'"},
        {{"--order"}, "Missing value after '--order'."},
        {{"--colour", "red"}, "identify does not take --colour"},
        {{"--preview=yes"}, "Unexpected value after '--preview'."},
        {{"stray"}, "unexpected argument 'stray'"},
    };
    for (const auto& c : cases) {
      const ParseResult r = parse(QStringList{"--data", "d.csv"} + c.args);
      QCOMPARE(r.status, ParseResult::Status::kError);
      QCOMPARE(r.error, c.error);
    }
    const ParseResult missing = parse({"--order", "3"});
    QCOMPARE(missing.status, ParseResult::Status::kError);
    QCOMPARE(missing.error, QStringLiteral("identify needs --data"));
  }

  void helpWinsAndListsEveryOption() {
    QCOMPARE(parse({"--help"}).status, ParseResult::Status::kHelp);  // even without --data
    const QString help = helpText("motorlab-cli", kSpec).simplified();
    QVERIFY(help.startsWith("usage: motorlab-cli identify --data FILE [options]"));
    QVERIFY(help.contains("--order N model order (an integer in [1, 8] or auto; default 4)"));
    QVERIFY(help.contains("--smooth HZ low-pass (a number in [0, 1000] Hz; default 8)"));
    QVERIFY(help.contains("--r R weight (a number in (0, 10]; default 0.1)"));
    QVERIFY(help.contains("--reference step|sine reference (one of step, sine; default step)"));
    QVERIFY(help.contains("--data FILE the recording (required)"));
    QVERIFY(help.contains("--help this help"));
  }

  void aDefaultTheTableRefusesIsAnInternalError() {
    const CommandSpec broken{"x", "", "", {OptionSpec::integer("n", "N", "", "0.5", 1, 8, "n")}};
    const ParseResult r = parseCommand(broken, {});
    QCOMPARE(r.status, ParseResult::Status::kInternal);
    QCOMPARE(r.error, QStringLiteral(
                          "the default of --n is refused: --n must be an integer in [1, 8], got '0.5'"));
  }
};

QTEST_GUILESS_MAIN(TestCommandOptions)
#include "test_command_options.moc"
