#include "app/workflow/csv_columns.hpp"

#include <QStringList>
#include <algorithm>
#include <fstream>

namespace motorlab::app::workflow {

namespace {

// The '# key: value' lines and the column-name row, parsed by core/ident's reader: a large
// recording is read once, by readCsv, not twice.
bool readHead(const QString& csv, ident::CsvTable& head, QString& error) {
  std::ifstream in(csv.toStdString(), std::ios::binary);
  if (!in) {
    error = QStringLiteral("%1: cannot open the file").arg(csv);
    return false;
  }
  std::string text, line;
  while (std::getline(in, line)) {
    text += line;
    text += '\n';
    const auto first = line.find_first_not_of(" \t\r");
    if (first != std::string::npos && line[first] != '#') break;  // the column-name row
  }
  auto table = ident::parseCsvTable(text);
  if (!table.ok()) {
    error = QStringLiteral("%1: %2").arg(csv, QString::fromStdString(table.error().message));
    return false;
  }
  head = std::move(table.value());
  return true;
}

const std::string* roleLine(const ident::CsvTable& head) {
  for (const auto& k : head.keys)
    if (k.key == "roles") return &k.value;
  return nullptr;
}

// The column whose role is "time" in a '# roles:' line, else the first.
std::string timeColumnOf(const ident::CsvTable& head) {
  if (const std::string* roles = roleLine(head)) {
    std::size_t column = 0, start = 0;
    while (start <= roles->size()) {
      std::size_t end = roles->find(',', start);
      if (end == std::string::npos) end = roles->size();
      std::string role = roles->substr(start, end - start);
      role.erase(0, role.find_first_not_of(" \t"));
      role.erase(role.find_last_not_of(" \t\r") + 1);
      if (role == "time" && column < head.columns.size()) return head.columns[column];
      ++column;
      start = end + 1;
    }
  }
  return head.columns.empty() ? std::string() : head.columns.front();
}

bool hasColumn(const ident::CsvTable& head, const std::string& name) {
  return std::find(head.columns.begin(), head.columns.end(), name) != head.columns.end();
}

QString names(const std::vector<ident::Channel>& channels) {
  QStringList list;
  for (const ident::Channel& c : channels) list << QString::fromStdString(c.name);
  return list.join(", ");
}

}  // namespace

bool chooseColumns(const QString& csv, const ident::CsvOptions& given,
                   const ident::ModelFile* model, ColumnChoice& out, QString& error) {
  out = ColumnChoice{};
  ident::CsvTable head;
  if (!readHead(csv, head, error)) return false;
  out.options = given;
  const auto missing = [&](const char* what, const std::string& name) {
    QStringList all;
    for (const std::string& c : head.columns) all << QString::fromStdString(c);
    error = QStringLiteral("%1: no %2 column '%3' (its columns: %4)")
                .arg(csv, QLatin1String(what), QString::fromStdString(name), all.join(", "));
    return false;
  };
  for (const std::string& name : given.input_columns)
    if (!hasColumn(head, name)) return missing("input", name);
  for (const std::string& name : given.output_columns)
    if (!hasColumn(head, name)) return missing("output", name);
  if (!given.time_column.empty() && !hasColumn(head, given.time_column))
    return missing("time", given.time_column);

  const bool ioGiven = !given.input_columns.empty() || !given.output_columns.empty();
  if (ioGiven) {
    out.source = ColumnSource::kGiven;
  } else if (model != nullptr && !model->inputs.empty() && !model->outputs.empty() &&
             std::all_of(model->inputs.begin(), model->inputs.end(),
                         [&](const ident::Channel& c) { return hasColumn(head, c.name); }) &&
             std::all_of(model->outputs.begin(), model->outputs.end(),
                         [&](const ident::Channel& c) { return hasColumn(head, c.name); })) {
    out.source = ColumnSource::kModelNames;
    for (const ident::Channel& c : model->inputs) out.options.input_columns.push_back(c.name);
    for (const ident::Channel& c : model->outputs) out.options.output_columns.push_back(c.name);
  } else {
    out.source = roleLine(head) != nullptr ? ColumnSource::kRoles : ColumnSource::kGuessed;
  }
  // With columns named, the reader no longer reads '# roles:' (it would take the first column
  // as time): the time column goes with them.
  if (out.options.time_column.empty() &&
      (out.source == ColumnSource::kModelNames || out.source == ColumnSource::kGiven))
    out.options.time_column = timeColumnOf(head);
  out.timeColumn = QString::fromStdString(
      out.options.time_column.empty() ? timeColumnOf(head) : out.options.time_column);
  return true;
}

bool readColumnNames(const QString& csv, QStringList& names, QString& error) {
  ident::CsvTable head;
  if (!readHead(csv, head, error)) return false;
  names.clear();
  for (const std::string& c : head.columns) names << QString::fromStdString(c);
  return true;
}

QString describeColumns(const QString& csv, const ident::Dataset& data, const ColumnChoice& c) {
  QString line =
      QStringLiteral("columns of %1: time %2; %3 %4; %5 %6")
          .arg(csv, c.timeColumn, data.inputs.size() == 1 ? "input" : "inputs", names(data.inputs),
               data.outputs.size() == 1 ? "output" : "outputs", names(data.outputs));
  // The sample time the model will carry, and what the reader assumed to get it.
  line += QStringLiteral("; %1 samples at Ts %2 s").arg(data.size()).arg(data.ts, 0, 'g', 6);
  for (const std::string& note : data.reading_notes)
    line += QStringLiteral("; %1").arg(QString::fromStdString(note));
  switch (c.source) {
    case ColumnSource::kGiven:
      return line;
    case ColumnSource::kModelNames:
      return line + QStringLiteral(" (the model's names)");
    case ColumnSource::kRoles:
      return line + QStringLiteral(" (the file's '# roles:' line)");
    case ColumnSource::kGuessed:
      if (data.nu() + data.ny() + 1 <= 3)
        return line + QStringLiteral(
                          " (in the order time, input, output: the file has no "
                          "'# roles:' line)");
      return line + QStringLiteral(
                        " (guessed: the file has no '# roles:' line, so the first "
                        "column is time, the last the output, the rest inputs)");
  }
  return line;
}

}  // namespace motorlab::app::workflow
