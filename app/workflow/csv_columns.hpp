// Which columns of a CSV recording identify and validate read, and one line that says so. The
// operator's choice first (motorlab-cli --time, --input, --output); for a validation next the
// model's own channel names when the file has them all (a validation run may carry more columns
// than the estimation run had); then the file's '# roles:' line; else core/ident's rule (time
// first, output last, the rest inputs). That rule is as often wrong as right on a file of more
// than three columns (EMPS's, for one), so the line says when it was used.
#pragma once

#include <QString>
#include <QStringList>

#include "core/ident/dataset.hpp"
#include "core/ident/model_file.hpp"

namespace motorlab::app::workflow {

enum class ColumnSource { kGiven, kModelNames, kRoles, kGuessed };

struct ColumnChoice {
  ident::CsvOptions options;  // what ident::readCsv is given
  ColumnSource source = ColumnSource::kGuessed;
  QString timeColumn;  // the time column's name, for the line
};

// Reads only the file's header block and column-name row. False with a message naming the file
// when that head cannot be read or a given column is not in it. model may be null.
bool chooseColumns(const QString& csv, const ident::CsvOptions& given,
                   const ident::ModelFile* model, ColumnChoice& out, QString& error);

// The file's column names, in file order, from its head alone (the Identify page's chooser).
bool readColumnNames(const QString& csv, QStringList& names, QString& error);

// "columns of FILE: time t; input u; outputs p, v; N samples at Ts X s", what the reader
// assumed (a time unit, jittered stamps) and, when the columns were guessed, why.
QString describeColumns(const QString& csv, const ident::Dataset& data, const ColumnChoice& c);

}  // namespace motorlab::app::workflow
