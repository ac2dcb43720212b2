#include "app/command_line/command_options.hpp"

#include <QCommandLineParser>
#include <cmath>

namespace motorlab::app::cli {

OptionSpec OptionSpec::flag(QString name, QString help) {
  OptionSpec o;
  o.name = std::move(name);
  o.type = Type::kFlag;
  o.help = std::move(help);
  return o;
}

OptionSpec OptionSpec::integer(QString name, QString valueName, QString unit, QString defaultValue,
                               double min, double max, QString help) {
  OptionSpec o = number(std::move(name), std::move(valueName), std::move(unit),
                        std::move(defaultValue), min, max, std::move(help));
  o.type = Type::kInteger;
  return o;
}

OptionSpec OptionSpec::number(QString name, QString valueName, QString unit, QString defaultValue,
                              double min, double max, QString help) {
  OptionSpec o;
  o.name = std::move(name);
  o.type = Type::kNumber;
  o.valueName = std::move(valueName);
  o.unit = std::move(unit);
  o.defaultValue = std::move(defaultValue);
  o.min = min;
  o.max = max;
  o.help = std::move(help);
  return o;
}

OptionSpec OptionSpec::text(QString name, QString valueName, QString help) {
  OptionSpec o;
  o.name = std::move(name);
  o.type = Type::kText;
  o.valueName = std::move(valueName);
  o.help = std::move(help);
  return o;
}

OptionSpec OptionSpec::choice(QString name, QStringList choices, QString defaultValue,
                              QString help) {
  OptionSpec o;
  o.name = std::move(name);
  o.type = Type::kChoice;
  o.valueName = choices.join(QLatin1Char('|'));
  o.choices = std::move(choices);
  o.defaultValue = std::move(defaultValue);
  o.help = std::move(help);
  return o;
}

OptionSpec OptionSpec::needed() const {
  OptionSpec o = *this;
  o.required = true;
  return o;
}

OptionSpec OptionSpec::above() const {
  OptionSpec o = *this;
  o.minExclusive = true;
  return o;
}

OptionSpec OptionSpec::orWord(const QString& word, qint64 value) const {
  OptionSpec o = *this;
  o.words.emplace_back(word, value);
  return o;
}

struct ParsedOptionsBuilder {
  static void set(ParsedOptions& p, const QString& name) { p.set_.insert(name); }
  static void integer(ParsedOptions& p, const QString& name, qint64 v) { p.integers_[name] = v; }
  static void number(ParsedOptions& p, const QString& name, double v) { p.numbers_[name] = v; }
  static void text(ParsedOptions& p, const QString& name, const QString& v) { p.texts_[name] = v; }
};

namespace {

// Short where that is exact ("1e+09"), every digit otherwise ("4294967295").
QString numberText(double v) {
  const QString brief = QString::number(v, 'g', 6);
  return brief.toDouble() == v ? brief : QString::number(v, 'g', 15);
}

// "[1, 60]", "(0, 1e+09]", "at most 100", "at least 0": the option's range for messages.
QString rangeText(const OptionSpec& o) {
  const bool lo = std::isfinite(o.min), hi = std::isfinite(o.max);
  if (lo && hi) {
    return QStringLiteral("in %1%2, %3]")
        .arg(o.minExclusive ? QLatin1Char('(') : QLatin1Char('['))
        .arg(numberText(o.min), numberText(o.max));
  }
  if (lo) {
    return (o.minExclusive ? QStringLiteral("above %1") : QStringLiteral("at least %1"))
        .arg(numberText(o.min));
  }
  if (hi) return QStringLiteral("at most %1").arg(numberText(o.max));
  return {};
}

// What a value must be: "an integer in [1, 60] or auto", "a number in (0, 100]", "one of a, b".
QString kindText(const OptionSpec& o) {
  switch (o.type) {
    case OptionSpec::Type::kInteger:
    case OptionSpec::Type::kNumber: {
      QString s = o.type == OptionSpec::Type::kInteger ? QStringLiteral("an integer")
                                                       : QStringLiteral("a number");
      const QString range = rangeText(o);
      if (!range.isEmpty()) s += QLatin1Char(' ') + range;
      for (const auto& w : o.words) s += QStringLiteral(" or ") + w.first;
      return s;
    }
    case OptionSpec::Type::kChoice:
      return QStringLiteral("one of ") + o.choices.join(QStringLiteral(", "));
    case OptionSpec::Type::kFlag:
    case OptionSpec::Type::kText:
      break;
  }
  return {};
}

bool inRange(const OptionSpec& o, double v) {
  return (o.minExclusive ? v > o.min : v >= o.min) && v <= o.max;
}

// Checks one value against its spec and stores it; false with the reason otherwise.
bool store(const OptionSpec& o, const QString& value, ParsedOptions& out, QString& error) {
  const auto refuse = [&] {
    error = QStringLiteral("--%1 must be %2, got '%3'").arg(o.name, kindText(o), value);
    return false;
  };
  switch (o.type) {
    case OptionSpec::Type::kFlag:
      return true;
    case OptionSpec::Type::kInteger: {
      for (const auto& w : o.words) {
        if (value == w.first) {
          ParsedOptionsBuilder::integer(out, o.name, w.second);
          return true;
        }
      }
      bool ok = false;
      const qint64 v = value.toLongLong(&ok, 10);
      if (!ok || !inRange(o, static_cast<double>(v))) return refuse();
      ParsedOptionsBuilder::integer(out, o.name, v);
      return true;
    }
    case OptionSpec::Type::kNumber: {
      bool ok = false;
      const double v = value.toDouble(&ok);
      if (!ok || !std::isfinite(v) || !inRange(o, v)) return refuse();
      ParsedOptionsBuilder::number(out, o.name, v);
      return true;
    }
    case OptionSpec::Type::kChoice:
      if (!o.choices.contains(value)) return refuse();
      ParsedOptionsBuilder::text(out, o.name, value);
      return true;
    case OptionSpec::Type::kText:
      if (value.isEmpty()) {
        error = QStringLiteral("--%1 needs a value").arg(o.name);
        return false;
      }
      ParsedOptionsBuilder::text(out, o.name, value);
      return true;
  }
  return true;
}

// Word-wraps text at `width` columns, continuation lines indented by `indent`.
QString wrap(const QString& text, int indent, int width) {
  QString out;
  int column = indent;
  for (const QString& word : text.split(QLatin1Char(' '), Qt::SkipEmptyParts)) {
    if (column > indent && column + 1 + word.size() > width) {
      out += QLatin1Char('\n') + QString(indent, QLatin1Char(' '));
      column = indent;
    } else if (column > indent) {
      out += QLatin1Char(' ');
      ++column;
    }
    out += word;
    column += static_cast<int>(word.size());
  }
  return out;
}

QString synopsisOf(const OptionSpec& o) {
  return o.type == OptionSpec::Type::kFlag ? QStringLiteral("--") + o.name
                                           : QStringLiteral("--%1 %2").arg(o.name, o.valueName);
}

}  // namespace

QString describe(const OptionSpec& o) {
  QStringList notes;
  QString kind = kindText(o);
  if (!o.unit.isEmpty()) kind += (kind.isEmpty() ? QString() : QStringLiteral(" ")) + o.unit;
  if (!kind.isEmpty()) notes << kind;
  if (o.required) {
    notes << QStringLiteral("required");
  } else if (!o.defaultValue.isEmpty()) {
    notes << QStringLiteral("default %1").arg(o.defaultValue);
  }
  return notes.isEmpty() ? o.help : QStringLiteral("%1 (%2)").arg(o.help, notes.join("; "));
}

ParseResult parseCommand(const CommandSpec& spec, const QStringList& arguments) {
  ParseResult r;
  QCommandLineParser parser;
  parser.setSingleDashWordOptionMode(QCommandLineParser::ParseAsLongOptions);
  const QCommandLineOption help({QStringLiteral("h"), QStringLiteral("help")},
                                QStringLiteral("this help"));
  parser.addOption(help);
  for (const OptionSpec& o : spec.options) {
    QCommandLineOption option(o.name, o.help);
    if (o.type != OptionSpec::Type::kFlag) option.setValueName(o.valueName);
    parser.addOption(option);
  }
  if (!parser.parse(QStringList{QStringLiteral("program")} + arguments)) {
    const QStringList unknown = parser.unknownOptionNames();
    if (unknown.isEmpty()) {
      r.error = parser.errorText();
    } else if (spec.name.isEmpty()) {
      r.error = QStringLiteral("unknown option --%1").arg(unknown.first());
    } else {
      r.error = QStringLiteral("%1 does not take --%2").arg(spec.name, unknown.first());
    }
    return r;
  }
  if (parser.isSet(help)) {
    r.status = ParseResult::Status::kHelp;
    return r;
  }
  if (!parser.positionalArguments().isEmpty()) {
    r.error = QStringLiteral("unexpected argument '%1'").arg(parser.positionalArguments().first());
    return r;
  }
  for (const OptionSpec& o : spec.options) {
    const bool given = parser.isSet(o.name);
    if (!given && o.required) {
      r.error = spec.name.isEmpty() ? QStringLiteral("--%1 is required").arg(o.name)
                                    : QStringLiteral("%1 needs --%2").arg(spec.name, o.name);
      return r;
    }
    if (given) ParsedOptionsBuilder::set(r.options, o.name);
    if (o.type == OptionSpec::Type::kFlag) continue;
    const QString value = given ? parser.value(o.name) : o.defaultValue;
    if (value.isEmpty() && !given) continue;  // optional, no default: absent
    if (!store(o, value, r.options, r.error)) {
      if (!given) {
        r.status = ParseResult::Status::kInternal;
        r.error = QStringLiteral("the default of --%1 is refused: %2").arg(o.name, r.error);
      }
      return r;
    }
  }
  r.status = ParseResult::Status::kOk;
  return r;
}

QString helpText(const QString& program, const CommandSpec& spec) {
  constexpr int kWidth = 100;
  QString usage = QStringLiteral("usage: ") + program;
  if (!spec.name.isEmpty()) usage += QLatin1Char(' ') + spec.name;
  for (const OptionSpec& o : spec.options) {
    if (o.required) usage += QLatin1Char(' ') + synopsisOf(o);
  }
  usage += QStringLiteral(" [options]\n");
  QString text = usage;
  if (!spec.description.isEmpty())
    text += QLatin1Char('\n') + wrap(spec.description, 0, kWidth) + '\n';
  text += QStringLiteral("\noptions:\n");
  int column = 0;
  for (const OptionSpec& o : spec.options)
    column = std::max(column, static_cast<int>(synopsisOf(o).size()));
  column = std::min(column, 28) + 4;
  const auto line = [&](const QString& synopsis, const QString& description) {
    QString l = QStringLiteral("  ") + synopsis;
    if (l.size() + 2 > column) {
      l += QLatin1Char('\n') + QString(column, QLatin1Char(' '));
    } else {
      l += QString(column - static_cast<int>(l.size()), QLatin1Char(' '));
    }
    return l + wrap(description, column, kWidth) + QLatin1Char('\n');
  };
  for (const OptionSpec& o : spec.options) text += line(synopsisOf(o), describe(o));
  text += line(QStringLiteral("--help"), QStringLiteral("this help"));
  return text;
}

}  // namespace motorlab::app::cli
