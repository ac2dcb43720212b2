// Command-line options from one table per command: each option's type, unit, default, allowed
// range and help line are written once, and the parser (Qt's QCommandLineParser), the value
// checks and the help text all come from that table. motorlab-cli and motorlab-sim use it.
//
//   const CommandSpec design{"design", "the MPC's gains on a model", "...",
//                            {OptionSpec::integer("np", "N", "samples", 30, 1, 60, "...")}};
//   const ParseResult r = parseCommand(design, args);
//   if (r.status == ParseResult::Status::kOk) r.options.integer("np");
//
// Integers are read as integers ("30.5" is refused, not truncated), numbers as finite doubles,
// both checked against their range; choices against their list. `--opt value` and
// `--opt=value` both work.
#pragma once

#include <QHash>
#include <QSet>
#include <QString>
#include <QStringList>
#include <limits>
#include <utility>
#include <vector>

namespace motorlab::app::cli {

struct OptionSpec {
  enum class Type { kFlag, kInteger, kNumber, kText, kChoice };

  QString name;  // "np" is given as --np
  Type type = Type::kFlag;
  QString valueName;     // in the help: "--np N"
  QString unit;          // "samples", "%", "s"; empty when the value has none
  QString defaultValue;  // used when the option is absent; empty: no default
  bool required = false;
  double min = -std::numeric_limits<double>::infinity();  // integer and number ranges
  double max = std::numeric_limits<double>::infinity();
  bool minExclusive = false;                      // (min, max] instead of [min, max]
  QStringList choices;                            // kChoice: the allowed words
  std::vector<std::pair<QString, qint64>> words;  // kInteger: words that stand for a value
  QString help;

  static OptionSpec flag(QString name, QString help);
  static OptionSpec integer(QString name, QString valueName, QString unit, QString defaultValue,
                            double min, double max, QString help);
  static OptionSpec number(QString name, QString valueName, QString unit, QString defaultValue,
                           double min, double max, QString help);
  static OptionSpec text(QString name, QString valueName, QString help);
  static OptionSpec choice(QString name, QStringList choices, QString defaultValue, QString help);

  // Builder-style modifiers for the table: .needed(), .above() (exclusive minimum),
  // .orWord("auto", 0).
  OptionSpec needed() const;
  OptionSpec above() const;
  OptionSpec orWord(const QString& word, qint64 value) const;
};

struct CommandSpec {
  QString name;         // "design"; empty for a program without commands (motorlab-sim)
  QString summary;      // one line, for the program's list of commands
  QString description;  // a paragraph for COMMAND --help
  std::vector<OptionSpec> options;
};

// The checked values of one command line. Accessors take names from the command's table;
// an absent option gives its default.
class ParsedOptions {
 public:
  bool isSet(const QString& name) const { return set_.contains(name); }
  bool flag(const QString& name) const { return set_.contains(name); }
  qint64 integer(const QString& name) const { return integers_.value(name); }
  double number(const QString& name) const { return numbers_.value(name); }
  QString text(const QString& name) const { return texts_.value(name); }

 private:
  friend struct ParsedOptionsBuilder;
  QSet<QString> set_;
  QHash<QString, qint64> integers_;
  QHash<QString, double> numbers_;
  QHash<QString, QString> texts_;
};

struct ParseResult {
  // kInternal: a default in the table fails its own check (a bug in the table, not the user's).
  enum class Status { kOk, kHelp, kError, kInternal };
  Status status = Status::kError;
  QString error;  // what is wrong, naming the option and what it allows
  ParsedOptions options;
};

// Parses the arguments after the command word (or after the program name when the spec has no
// name). --help gives Status::kHelp.
ParseResult parseCommand(const CommandSpec& spec, const QStringList& arguments);

// "usage: PROGRAM COMMAND --model FILE [options]", the description, then every option with its
// value, unit, range and default.
QString helpText(const QString& program, const CommandSpec& spec);

// One option's help line: "prediction horizon Np (an integer in [1, 60] samples; default 30)".
QString describe(const OptionSpec& option);

}  // namespace motorlab::app::cli
