#include "app/files/file_refusal.hpp"

#include <QCoreApplication>
#include <QFile>
#include <QRegularExpression>

namespace motorlab::app {

namespace {

QString tr(const char* text) {
  return QCoreApplication::translate("FileRefusal", text);
}

// Control characters (and the replacement character that stands for bytes that are not UTF-8)
// become '?'; a quoted excerpt longer than kMaxQuoted, unless it is the path, is cut with "…".
QString readable(const QString& message, const QString& path) {
  QString out = message;
  for (QChar& c : out)
    if (!c.isPrint() || c == QChar::ReplacementCharacter) c = QLatin1Char('?');
  static const QRegularExpression quoted(
      QStringLiteral("'([^']{%1})([^']+)'").arg(kMaxQuoted));
  QString cut;
  qsizetype at = 0;
  for (auto it = quoted.globalMatch(out); it.hasNext();) {
    const QRegularExpressionMatch m = it.next();
    cut += out.mid(at, m.capturedStart() - at);
    cut += m.captured(1) + m.captured(2) == path
               ? m.captured(0)
               : QStringLiteral("'%1…'").arg(m.captured(1));
    at = m.capturedEnd();
  }
  return cut + out.mid(at);
}

}  // namespace

QString fileRefusal(const QString& path, const std::string& readerMessage) {
  QFile file(path);
  if (file.open(QIODevice::ReadOnly)) {
    const QByteArray head = file.read(4096);
    if (head.isEmpty()) return tr("%1: the file is empty").arg(path);
    if (head.contains('\0')) return tr("%1: not a text file (it holds binary data)").arg(path);
  }
  const QString message = readable(QString::fromStdString(readerMessage), path);
  // The readers name the path themselves, most of them first.
  return message.contains(path) ? message : QStringLiteral("%1: %2").arg(path, message);
}

}  // namespace motorlab::app
